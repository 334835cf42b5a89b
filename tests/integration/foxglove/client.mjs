// A Foxglove WebSocket client nobody here wrote (@foxglove/ws-protocol over
// ws) watching one run of formation-server's /foxglove endpoint: it
// subscribes to every advertised channel, decodes each message's JSON payload,
// checks its shape, and prints one JSON line of what it saw for
// test_foxglove.py to judge.
//
//   node client.mjs URL [--probe-errors]
//
// --probe-errors first sends what the server must answer with an error
// status but survive: an unknown op, bad JSON, a binary message, an unknown
// channel, a subscription with a key it does not take, a message nested
// 30,000 deep, and (once subscribed) a subscription id already in use.
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol"; // CommonJS: its exports are the default

const { FoxgloveClient } = wsProtocol;
const [url, ...flags] = process.argv.slice(2);
const probe = flags.includes("--probe-errors");

const result = {
  protocol: null,
  serverInfo: null,
  channels: [],
  counts: {},        // topic → messages decoded
  agents: {},        // topic → the distinct lengths of its positions / poses
  monotonic: true,   // per subscription, receive timestamps never went back
  failures: [],      // payloads that did not have the advertised shape
  statuses: [],
  close: null,
  errors: [],
};
const decoder = new TextDecoder();
const topicOf = new Map();  // subscription id → topic
const lastStamp = new Map(); // subscription id → last timestamp (bigint)

function fail(topic, why, payload) {
  if (result.failures.length < 20) result.failures.push({ topic, why, payload });
}

function isPoint(p) {
  return typeof p?.x === "number" && typeof p?.y === "number";
}

// The payload's own timestamp {sec, nsec} says the same as the binary one.
function checkStamp(topic, stamp, ns) {
  if (BigInt(stamp?.sec) * 1000000000n + BigInt(stamp?.nsec) !== ns) {
    fail(topic, "timestamp differs from the message's", stamp);
  }
}

function noteLength(topic, n) {
  result.agents[topic] ??= [];
  if (!result.agents[topic].includes(n)) result.agents[topic].push(n);
}

function check(topic, m, ns) {
  switch (topic) {
    case "/formation/agents":
    case "/formation/desired":
      checkStamp(topic, m.timestamp, ns);
      if (!Array.isArray(m.positions) || !m.positions.every(isPoint)) fail(topic, "positions", m);
      if (m.velocities !== undefined && !m.velocities.every(isPoint)) fail(topic, "velocities", m);
      noteLength(topic, m.positions?.length);
      break;
    case "/formation/metrics":
      if (typeof m.t !== "number" || typeof m.error !== "number") fail(topic, "t or error", m);
      if (m.min_distance !== null && typeof m.min_distance !== "number") fail(topic, "min_distance", m);
      if (BigInt(Math.round(m.t * 1e9)) !== ns) fail(topic, "t differs from the timestamp", m);
      break;
    case "/formation/poses":
      checkStamp(topic, m.timestamp, ns);
      if (m.frame_id !== "world") fail(topic, "frame_id", m);
      if (!m.poses.every((p) => p.position.z === 0 && p.orientation.w === 1 && isPoint(p.position))) {
        fail(topic, "poses", m);
      }
      noteLength(topic, m.poses.length);
      break;
    default:
      fail(topic, "unknown topic", m);
  }
}

function finish(code) {
  process.stdout.write(JSON.stringify(result) + "\n");
  process.exit(code);
}

const timer = setTimeout(() => {
  result.errors.push("timed out");
  finish(1);
}, 60000);

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });

client.on("open", () => {
  result.protocol = ws.protocol;
});
client.on("error", (e) => result.errors.push(String(e?.message ?? e)));
client.on("serverInfo", (info) => {
  result.serverInfo = info;
});
client.on("status", (s) => result.statuses.push(s));

client.on("advertise", (channels) => {
  result.channels.push(...channels);
  if (probe) {
    ws.send(JSON.stringify({ op: "frobnicate" }));
    ws.send("{not json");
    ws.send(new Uint8Array([1, 0, 0, 0, 0]));
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 99, channelId: 99 }] }));
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 98, channelId: 1, topic: "x" }] }));
    ws.send(`{"op":"subscribe","subscriptions":${"[".repeat(30000)}${"]".repeat(30000)}}`);
  }
  for (const c of channels) topicOf.set(client.subscribe(c.id), c.topic);
  if (probe) {
    const [first] = topicOf.keys();
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: first, channelId: channels[0].id }] }));
  }
});

client.on("message", ({ subscriptionId, timestamp, data }) => {
  const topic = topicOf.get(subscriptionId) ?? `?${subscriptionId}`;
  result.counts[topic] = (result.counts[topic] ?? 0) + 1;
  const previous = lastStamp.get(subscriptionId);
  if (previous !== undefined && timestamp < previous) result.monotonic = false;
  lastStamp.set(subscriptionId, timestamp);
  let payload;
  try {
    payload = JSON.parse(decoder.decode(data));
  } catch (e) {
    fail(topic, "not JSON: " + e.message);
    return;
  }
  check(topic, payload, timestamp);
});

client.on("close", (event) => {
  clearTimeout(timer);
  result.close = { code: event.code, reason: event.reason };
  finish(0);
});
