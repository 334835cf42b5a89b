// The agents on a canvas: trails, desired positions (the formation's outline),
// and the detection radius R and avoidance radius r around each agent.

const COLORS = ["#2563eb", "#dc2626", "#16a34a", "#d97706", "#7c3aed", "#0891b2", "#db2777", "#65a30d",
  "#ea580c", "#4f46e5"];
const TRAIL = 400; // points per agent

export class Scene {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.reset({ R: null, r: null });
  }

  reset({ R, r }) {
    this.R = R;
    this.r = r;
    this.trails = [];
    this.z = null;
    this.desired = null;
    this.t = 0;
    this.seq = null;
    this.segment = null;
    this.view = null;
    this.dirty = true;
    this.drawn = { agents: 0, desired: 0, seq: null, segment: null, goal: [] };
  }

  // one frame of the stream: its seq, segment and t, the agents z and the
  // desired positions it carries (the frame's "desired", z_d at its t)
  update({ seq, segment, t, z, desired }) {
    this.seq = seq;
    this.segment = segment;
    this.t = t;
    this.z = z;
    this.desired = desired;
    z.forEach((p, i) => {
      const trail = this.trails[i] || (this.trails[i] = []);
      trail.push(p);
      if (trail.length > TRAIL) trail.shift();
    });
    this.dirty = true;
  }

  fit() {
    const pts = (this.z || []).concat(this.desired || []);
    if (!pts.length) return { cx: 0, cy: 0, span: 10 };
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    for (const [x, y] of pts) {
      x0 = Math.min(x0, x); x1 = Math.max(x1, x);
      y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    const pad = Math.max(this.R || 0, 0.5) * 1.3;
    const target = { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2,
      span: Math.max(x1 - x0 + 2 * pad, (y1 - y0 + 2 * pad) * (this.canvas.width / this.canvas.height), 4) };
    if (!this.view) return target;
    // follow smoothly; zoom out at once when something would leave the view
    const k = 0.15;
    return {
      cx: this.view.cx + k * (target.cx - this.view.cx),
      cy: this.view.cy + k * (target.cy - this.view.cy),
      span: target.span > this.view.span ? target.span : this.view.span + k * (target.span - this.view.span),
    };
  }

  // Draws when something changed; returns whether it drew.
  draw() {
    if (!this.dirty) return false;
    this.dirty = false;
    const { ctx, canvas } = this;
    const w = canvas.width;
    const h = canvas.height;
    this.view = this.fit();
    const unit = w / this.view.span; // pixels per world unit
    const X = (x) => w / 2 + (x - this.view.cx) * unit;
    const Y = (y) => h / 2 - (y - this.view.cy) * unit;
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, w, h);
    this.grid(X, Y, unit);
    const z = this.z || [];
    const desired = this.desired || [];
    // the desired formation: outline and squares
    if (desired.length) {
      ctx.strokeStyle = "rgba(107, 114, 128, 0.6)";
      ctx.setLineDash([4, 4]);
      ctx.lineWidth = 1;
      ctx.beginPath();
      desired.forEach(([x, y], i) => (i ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
      ctx.closePath();
      ctx.stroke();
      ctx.setLineDash([]);
    }
    desired.forEach(([x, y], i) => {
      ctx.strokeStyle = COLORS[i % COLORS.length];
      ctx.lineWidth = 1.5;
      ctx.strokeRect(X(x) - 5, Y(y) - 5, 10, 10);
    });
    // trails
    this.trails.forEach((trail, i) => {
      ctx.strokeStyle = COLORS[i % COLORS.length];
      ctx.globalAlpha = 0.45;
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      trail.forEach(([x, y], k) => (k ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
      ctx.stroke();
      ctx.globalAlpha = 1;
    });
    // radii, agents, their offsets to the goal
    let agents = 0;
    z.forEach(([x, y], i) => {
      const color = COLORS[i % COLORS.length];
      if (this.R) {
        ctx.strokeStyle = "rgba(37, 99, 235, 0.35)";
        ctx.setLineDash([3, 3]);
        ctx.lineWidth = 1;
        ctx.beginPath();
        ctx.arc(X(x), Y(y), this.R * unit, 0, 2 * Math.PI);
        ctx.stroke();
        ctx.setLineDash([]);
      }
      if (this.r) {
        ctx.fillStyle = "rgba(220, 38, 38, 0.10)";
        ctx.strokeStyle = "rgba(220, 38, 38, 0.6)";
        ctx.beginPath();
        ctx.arc(X(x), Y(y), this.r * unit, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
      }
      if (desired[i]) {
        ctx.strokeStyle = color;
        ctx.globalAlpha = 0.3;
        ctx.beginPath();
        ctx.moveTo(X(x), Y(y));
        ctx.lineTo(X(desired[i][0]), Y(desired[i][1]));
        ctx.stroke();
        ctx.globalAlpha = 1;
      }
      ctx.fillStyle = color;
      ctx.beginPath();
      ctx.arc(X(x), Y(y), 6, 0, 2 * Math.PI);
      ctx.fill();
      ctx.fillStyle = "#111827";
      ctx.font = "11px system-ui, sans-serif";
      ctx.textAlign = "left";
      ctx.textBaseline = "bottom";
      ctx.fillText(String(i), X(x) + 7, Y(y) - 4);
      agents++;
    });
    ctx.fillStyle = "#111827";
    ctx.font = "13px system-ui, sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    ctx.fillText(`t = ${this.t.toFixed(2)} s`, 10, 8);
    this.drawn = { agents, desired: desired.length, seq: this.seq, segment: this.segment,
      goal: desired };
    return true;
  }

  grid(X, Y, unit) {
    const { ctx, canvas } = this;
    const span = this.view.span;
    const raw = span / 8;
    const p = 10 ** Math.floor(Math.log10(raw));
    const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
    const halfW = canvas.width / 2 / unit;
    const halfH = canvas.height / 2 / unit;
    ctx.lineWidth = 1;
    ctx.font = "10px system-ui, sans-serif";
    ctx.fillStyle = "#9ca3af";
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    for (let gx = Math.ceil((this.view.cx - halfW) / step) * step; gx <= this.view.cx + halfW; gx += step) {
      ctx.strokeStyle = Math.abs(gx) < step / 1e6 ? "#9ca3af" : "#eef0f3";
      ctx.beginPath();
      ctx.moveTo(X(gx), 0);
      ctx.lineTo(X(gx), canvas.height);
      ctx.stroke();
      ctx.fillText(String(+gx.toPrecision(6)), X(gx) + 2, canvas.height - 14);
    }
    for (let gy = Math.ceil((this.view.cy - halfH) / step) * step; gy <= this.view.cy + halfH; gy += step) {
      ctx.strokeStyle = Math.abs(gy) < step / 1e6 ? "#9ca3af" : "#eef0f3";
      ctx.beginPath();
      ctx.moveTo(0, Y(gy));
      ctx.lineTo(canvas.width, Y(gy));
      ctx.stroke();
      ctx.fillText(String(+gy.toPrecision(6)), 2, Y(gy) + 2);
    }
  }
}
