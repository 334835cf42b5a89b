// The JSON streaming protocol of /api/v1/stream (docs/streaming.md).
import { accessToken } from "./api.js";

const CLOSE_REASONS = {
  1000: "the run ended",
  1001: "the server is going away (stopping)",
  1003: "the server refused a binary message",
  1006: "the connection was lost",
  1008: "the server refused the request",
  1009: "a message was too big for the server",
  1011: "the run failed inside the server",
};

export function describeClose(code, reason) {
  const text = CLOSE_REASONS[code] || "closed";
  return `${text} (close ${code}${reason ? `: ${reason}` : ""})`;
}

// Browsers cannot set headers on a WebSocket: the token goes in the query.
export function streamUrl(loc = window.location, token = accessToken()) {
  const query = token ? `?token=${encodeURIComponent(token)}` : "";
  return `${loc.protocol === "https:" ? "wss:" : "ws:"}//${loc.host}/api/v1/stream${query}`;
}

// handlers: {open, frame(m), summary(m), error(problem), close(code, reason)}
export class Stream {
  constructor(start, handlers) {
    this.handlers = handlers;
    this.closed = false;
    this.ws = new WebSocket(streamUrl());
    this.ws.addEventListener("open", () => {
      this.ws.send(JSON.stringify({ type: "start", ...start }));
      handlers.open?.();
    });
    this.ws.addEventListener("message", (e) => {
      let m;
      try {
        m = JSON.parse(e.data);
      } catch {
        handlers.error?.({ title: "Bad message", detail: "the server sent something that is not JSON" });
        return;
      }
      if (m.type === "frame") handlers.frame?.(m);
      else if (m.type === "summary") handlers.summary?.(m);
      else if (m.type === "error") handlers.error?.(m.problem || { title: "Error", detail: JSON.stringify(m) });
    });
    this.ws.addEventListener("close", (e) => {
      this.closed = true;
      handlers.close?.(e.code, e.reason);
    });
  }

  send(message) {
    if (this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(message));
  }

  pause() { this.send({ type: "pause" }); }
  resume() { this.send({ type: "resume" }); }
  speed(speed) { this.send({ type: "speed", speed }); }
  retarget(formation) { this.send({ type: "retarget", formation }); }
  stop() { this.send({ type: "stop" }); }
}
