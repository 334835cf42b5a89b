// Eigenvalues on the complex plane (SVG): the imaginary axis marked, the open
// right half-plane shaded; one marker per eigenvalue with its value in data-re/-im.
import { format } from "./complex.js";

const SVG = "http://www.w3.org/2000/svg";
const W = 420;
const H = 300;
const PAD = 34;

function el(name, attrs, parent) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function niceStep(span) {
  const raw = span / 5;
  const p = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw) ?? raw;
}

// series: [{name, label, points: [[re, im], …], filled}]
export function drawComplexPlane(container, series) {
  container.textContent = "";
  const all = series.flatMap((s) => s.points);
  let maxRe = Math.max(1, ...all.map((z) => Math.abs(z[0])));
  let maxIm = Math.max(1, ...all.map((z) => Math.abs(z[1])));
  maxRe *= 1.15;
  maxIm *= 1.15;
  // equal scales on both axes
  const scale = Math.min((W - 2 * PAD) / (2 * maxRe), (H - 2 * PAD) / (2 * maxIm));
  const cx = W / 2;
  const cy = H / 2;
  const x = (re) => cx + re * scale;
  const y = (imag) => cy - imag * scale;
  const svg = el("svg", { viewBox: `0 0 ${W} ${H}`, width: "100%", class: "complex-plane",
    "data-testid": "complex-plane" }, container);
  el("title", {}, svg).textContent = "Eigenvalues in the complex plane";
  el("rect", { x: cx, y: 0, width: W - cx, height: H, class: "stable-region" }, svg);
  const step = niceStep(Math.max((W / 2 - PAD) / scale, (H / 2 - PAD) / scale));
  const ticks = el("g", { class: "ticks" }, svg);
  for (let k = -Math.floor(cx / scale / step); k * step * scale <= W / 2; k++) {
    if (k === 0) continue;
    const px = x(k * step);
    el("line", { x1: px, y1: cy - 4, x2: px, y2: cy + 4 }, ticks);
    el("text", { x: px, y: cy + 16, "text-anchor": "middle" }, ticks).textContent = +(k * step).toPrecision(3);
  }
  for (let k = -Math.floor(cy / scale / step); k * step * scale <= H / 2; k++) {
    if (k === 0) continue;
    const py = y(k * step);
    el("line", { x1: cx - 4, y1: py, x2: cx + 4, y2: py }, ticks);
    el("text", { x: cx - 7, y: py + 4, "text-anchor": "end" }, ticks).textContent = `${+(k * step).toPrecision(3)}i`;
  }
  el("line", { x1: 0, y1: cy, x2: W, y2: cy, class: "axis real-axis" }, svg);
  el("line", { x1: cx, y1: 0, x2: cx, y2: H, class: "axis imaginary-axis", "data-testid": "imaginary-axis" }, svg);
  el("text", { x: W - 6, y: cy - 6, "text-anchor": "end", class: "axis-label" }, svg).textContent = "Re";
  el("text", { x: cx + 6, y: 14, class: "axis-label" }, svg).textContent = "Im";
  for (const s of series) {
    const g = el("g", { class: `series ${s.name}`, "data-series": s.name }, svg);
    for (const z of s.points) {
      const m = el("circle", { cx: x(z[0]), cy: y(z[1]), r: 5, class: s.filled ? "filled" : "hollow",
        "data-re": z[0], "data-im": z[1] }, g);
      el("title", {}, m).textContent = `${s.label}: ${format(z)}`;
    }
  }
  return svg;
}
