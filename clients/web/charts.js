// Time-series charts on a canvas: formation error (log scale) and minimum
// distance with the radii marked.
import { formatReal } from "./complex.js";

export class TimeChart {
  // options: {log, color, references: [{value, label, color}]}
  constructor(canvas, { log = false, color = "#2563eb", references = [] } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.log = log;
    this.color = color;
    this.references = references;
    this.points = [];
    this.tEnd = 1;
    this.markers = []; // times of retargets: the first frame of each new segment
    this.dirty = true;
  }

  reset(tEnd, references = this.references) {
    this.points = [];
    this.markers = [];
    this.tEnd = tEnd;
    this.references = references;
    this.dirty = true;
    this.canvas.dataset.points = "0";
    this.canvas.dataset.markers = "";
  }

  add(t, value) {
    if (value === null || value === undefined || !Number.isFinite(value)) return;
    if (this.log && value <= 0) value = Number.MIN_VALUE;
    this.points.push([t, value]);
    this.canvas.dataset.points = String(this.points.length);
    this.dirty = true;
  }

  // a vertical marker at t, labelled (e.g. the new segment's number)
  mark(t, label = "") {
    this.markers.push({ t, label });
    this.canvas.dataset.markers = this.markers.map((m) => m.t).join(" ");
    this.dirty = true;
  }

  draw() {
    if (!this.dirty) return;
    this.dirty = false;
    const { ctx, canvas } = this;
    const w = canvas.width;
    const h = canvas.height;
    const left = 48;
    const right = 8;
    const top = 10;
    const bottom = 24;
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, w, h);
    const values = this.points.map((p) => p[1]).concat(this.references.map((r) => r.value));
    const f = this.log ? (v) => Math.log10(Math.max(v, 1e-300)) : (v) => v;
    let lo = values.length ? Math.min(...values.map(f)) : 0;
    let hi = values.length ? Math.max(...values.map(f)) : 1;
    if (this.log) {
      lo = Math.floor(Math.max(lo, hi - 14));
      hi = Math.ceil(hi + 1e-9);
    } else {
      lo = Math.min(0, lo);
      hi = hi + 0.1 * (hi - lo || 1);
    }
    if (hi <= lo) hi = lo + 1;
    const tEnd = Math.max(this.tEnd, ...this.points.map((p) => p[0]));
    const X = (t) => left + (t / tEnd) * (w - left - right);
    const Y = (v) => top + (1 - (Math.max(f(v), lo) - lo) / (hi - lo)) * (h - top - bottom);
    // grid and labels
    ctx.font = "11px system-ui, sans-serif";
    ctx.strokeStyle = "#e5e7eb";
    ctx.fillStyle = "#4b5563";
    ctx.lineWidth = 1;
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    const steps = this.log ? Math.min(hi - lo, 7) : 4;
    for (let k = 0; k <= steps; k++) {
      const fv = lo + ((hi - lo) * k) / steps;
      const py = top + (1 - k / steps) * (h - top - bottom);
      ctx.beginPath();
      ctx.moveTo(left, py);
      ctx.lineTo(w - right, py);
      ctx.stroke();
      const label = this.log ? `1e${Math.round(fv)}` : formatReal(fv, 3);
      ctx.fillText(label, left - 4, py);
    }
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (let k = 0; k <= 5; k++) {
      const t = (tEnd * k) / 5;
      ctx.fillText(`${formatReal(t, 3)} s`, X(t), h - bottom + 6);
    }
    for (const { t, label } of this.markers) {
      ctx.strokeStyle = "#a855f7";
      ctx.setLineDash([2, 3]);
      ctx.beginPath();
      ctx.moveTo(X(t), top);
      ctx.lineTo(X(t), h - bottom);
      ctx.stroke();
      if (label) {
        ctx.fillStyle = "#7e22ce";
        ctx.textAlign = "left";
        ctx.textBaseline = "top";
        ctx.fillText(label, X(t) + 3, top + 2);
      }
    }
    ctx.setLineDash([]);
    for (const r of this.references) {
      ctx.strokeStyle = r.color;
      ctx.setLineDash([6, 4]);
      ctx.beginPath();
      ctx.moveTo(left, Y(r.value));
      ctx.lineTo(w - right, Y(r.value));
      ctx.stroke();
      ctx.fillStyle = r.color;
      ctx.textAlign = "left";
      ctx.textBaseline = "bottom";
      ctx.fillText(r.label, left + 4, Y(r.value) - 1);
    }
    ctx.setLineDash([]);
    ctx.strokeStyle = this.color;
    ctx.lineWidth = 2;
    ctx.beginPath();
    this.points.forEach(([t, v], i) => (i ? ctx.lineTo(X(t), Y(v)) : ctx.moveTo(X(t), Y(v))));
    ctx.stroke();
    ctx.strokeStyle = "#9ca3af";
    ctx.lineWidth = 1;
    ctx.strokeRect(left, top, w - left - right, h - top - bottom);
  }
}
