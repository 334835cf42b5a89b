// The two charts of a sweep: the histogram of the runs' minimum distances
// (the aggregate's bins, with r marked) and the scatter of final error (log
// scale) against settling time, one dot per settled run.
import { formatReal } from "./complex.js";

const MARGIN = { left: 48, right: 8, top: 10, bottom: 24 };

function frame(canvas) {
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.font = "11px system-ui, sans-serif";
  const inner = {
    x: MARGIN.left, y: MARGIN.top,
    w: canvas.width - MARGIN.left - MARGIN.right, h: canvas.height - MARGIN.top - MARGIN.bottom,
  };
  return { ctx, inner };
}

function axes(ctx, inner, { xLabels, yLabels }) {
  ctx.fillStyle = "#4b5563";
  ctx.textAlign = "center";
  ctx.textBaseline = "top";
  for (const [x, text] of xLabels) ctx.fillText(text, x, inner.y + inner.h + 6);
  ctx.textAlign = "right";
  ctx.textBaseline = "middle";
  for (const [y, text] of yLabels) ctx.fillText(text, inner.x - 4, y);
  ctx.strokeStyle = "#9ca3af";
  ctx.lineWidth = 1;
  ctx.strokeRect(inner.x, inner.y, inner.w, inner.h);
}

// histogram: {edges, counts} (null: no run yet); r: the avoidance radius or null.
export function drawHistogram(canvas, histogram, r) {
  const { ctx, inner } = frame(canvas);
  canvas.dataset.runs = histogram ? String(histogram.counts.reduce((a, b) => a + b, 0)) : "0";
  if (!histogram) return axes(ctx, inner, { xLabels: [], yLabels: [] });
  const { edges, counts } = histogram;
  const lo = Math.min(edges[0], r ?? edges[0]);
  const hi = Math.max(edges.at(-1), lo + 1e-9);
  const top = Math.max(...counts, 1);
  const X = (v) => inner.x + ((v - lo) / (hi - lo)) * inner.w;
  const Y = (c) => inner.y + (1 - c / top) * inner.h;
  ctx.fillStyle = "#16a34a";
  counts.forEach((c, k) => {
    const x0 = X(edges[k]);
    const x1 = Math.max(X(edges[k + 1]), x0 + 2);
    ctx.fillRect(x0, Y(c), x1 - x0 - 1, inner.y + inner.h - Y(c));
  });
  if (r !== null && r !== undefined) {
    ctx.strokeStyle = "#dc2626";
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    ctx.moveTo(X(r), inner.y);
    ctx.lineTo(X(r), inner.y + inner.h);
    ctx.stroke();
    ctx.setLineDash([]);
  }
  axes(ctx, inner, {
    xLabels: [0, 0.5, 1].map((f) => [inner.x + f * inner.w, formatReal(lo + f * (hi - lo), 3)]),
    yLabels: [[Y(0), "0"], [Y(top), String(top)]],
  });
}

// runs: the recorded runs ({final_error, settling_time}); threshold: the
// convergence threshold, dashed.
export function drawScatter(canvas, runs, threshold) {
  const { ctx, inner } = frame(canvas);
  const points = runs.filter((r) => Number.isFinite(r.settling_time) && r.final_error > 0);
  canvas.dataset.points = String(points.length);
  if (!points.length) return axes(ctx, inner, { xLabels: [], yLabels: [] });
  const logs = points.map((p) => Math.log10(p.final_error)).concat([Math.log10(threshold)]);
  const lo = Math.floor(Math.min(...logs));
  const hi = Math.max(Math.ceil(Math.max(...logs)), lo + 1);
  const tEnd = Math.max(...points.map((p) => p.settling_time), 1e-9);
  const X = (t) => inner.x + (t / tEnd) * inner.w;
  const Y = (e) => inner.y + (1 - (Math.log10(e) - lo) / (hi - lo)) * inner.h;
  ctx.strokeStyle = "#2563eb";
  ctx.setLineDash([6, 4]);
  ctx.beginPath();
  ctx.moveTo(inner.x, Y(threshold));
  ctx.lineTo(inner.x + inner.w, Y(threshold));
  ctx.stroke();
  ctx.setLineDash([]);
  ctx.fillStyle = "#b45309";
  for (const p of points) {
    ctx.beginPath();
    ctx.arc(X(p.settling_time), Y(p.final_error), 2.5, 0, 2 * Math.PI);
    ctx.fill();
  }
  axes(ctx, inner, {
    xLabels: [0, 0.5, 1].map((f) => [inner.x + f * inner.w, `${formatReal(f * tEnd, 3)} s`]),
    yLabels: [[inner.y + inner.h, `1e${lo}`], [inner.y, `1e${hi}`]],
  });
}
