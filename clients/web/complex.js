// Complex numbers as the API writes them: [re, im] pairs.

const NUMBER = String.raw`[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?`;
const PURE_IMAGINARY = new RegExp(`^([+-]?(?:(?:\\d+\\.?\\d*|\\.\\d+)(?:[eE][+-]?\\d+)?)?)\\*?[ij]$`);
const FULL = new RegExp(`^(${NUMBER})([+-](?:\\d+\\.?\\d*|\\.\\d+)?(?:[eE][+-]?\\d+)?)\\*?[ij]$`);
const REAL = new RegExp(`^${NUMBER}$`);

// "2", "-0.5", "1+2i", "3-i", "-4j", "[1, 2]" → [re, im]; throws on anything else.
export function parseComplex(text) {
  const s = text.trim().replace(/\s+/g, "");
  if (REAL.test(s)) return [Number(s), 0];
  if (s.startsWith("[") && s.endsWith("]")) {
    const parts = s.slice(1, -1).split(",");
    if (parts.length === 2 && parts.every((p) => REAL.test(p))) return [Number(parts[0]), Number(parts[1])];
  }
  let m = PURE_IMAGINARY.exec(s);
  if (m) return [0, imaginaryCoefficient(m[1])];
  m = FULL.exec(s);
  if (m) return [Number(m[1]), imaginaryCoefficient(m[2])];
  throw new Error(`"${text.trim()}" is not a number or a complex number like 1+2i`);
}

function imaginaryCoefficient(text) {
  if (text === undefined || text === "" || text === "+") return 1;
  if (text === "-") return -1;
  return Number(text);
}

// Splits a row of entries at commas or whitespace, keeping "[a, b]" whole
// (a complex entry is written without spaces, "1+2i", or as "[1, 2]").
export function splitEntries(row) {
  return row.replace(/\[\s*([^\],]+?)\s*,\s*([^\]]+?)\s*\]/g, "[$1;$2]")
    .split(/[\s,]+/).filter((e) => e !== "").map((e) => e.replace(";", ","));
}

export const re = (z) => z[0];
export const im = (z) => z[1];
export const abs = (z) => Math.hypot(z[0], z[1]);

export function format(z, digits = 4) {
  const [a, b] = z;
  const r = formatReal(a, digits);
  if (Math.abs(b) < 1e-12 * Math.max(1, Math.abs(a))) return r;
  const i = formatReal(Math.abs(b), digits);
  return `${r} ${b < 0 ? "−" : "+"} ${i}i`;
}

export function formatReal(x, digits = 4) {
  if (x === null || x === undefined) return "—";
  if (!Number.isFinite(x)) return String(x);
  if (x === 0) return "0";
  const a = Math.abs(x);
  const text = a >= 1e5 || a < 1e-3 ? x.toExponential(digits - 1) : Number(x.toPrecision(digits)).toString();
  return text.replace("-", "−");
}
