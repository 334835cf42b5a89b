// Desired formations z_d(t) = c(t) + s(t) e^{iθ(t)} (p_i − p̄), evaluated in the
// browser from the spec sent to the server and the basis points it answered
// (POST /api/v1/formations), with the server's defaults: s = 1, θ = 0, c = 0,
// and for the paper's hexagon s = side, c(t) = t + i sin t.

// A time function as the API writes it: a number, or {kind: constant|linear|sine|sum, …}.
export function evaluate(f, t) {
  if (typeof f === "number") return f;
  switch (f.kind) {
    case "constant": return f.value ?? 0;
    case "linear": return (f.offset ?? 0) + (f.rate ?? 0) * t;
    case "sine": return (f.offset ?? 0) + (f.amplitude ?? 0) * Math.sin((f.omega ?? 0) * t + (f.phase ?? 0));
    case "sum": return (f.terms ?? []).reduce((acc, term) => acc + evaluate(term, t), 0);
    default: throw new Error(`unknown time function kind ${f.kind}`);
  }
}

export class DesiredFormation {
  // spec: the FormationSpec sent; basisPoints: the Formation's basis_points ([re, im] pairs).
  constructor(spec, basisPoints) {
    this.spec = spec;
    const paper = spec.shape && spec.shape.kind === "paper_hexagon";
    const side = paper ? (spec.shape.side ?? 1) : 1;
    const given = (f) => f !== undefined && f !== null;
    this.scale = given(spec.scale) ? spec.scale : (paper ? side : 1);
    this.rotation = given(spec.rotation) ? spec.rotation : 0;
    const c = spec.centroid || {};
    this.cx = given(c.x) ? c.x : (paper ? { kind: "linear", offset: 0, rate: 1 } : 0);
    this.cy = given(c.y) ? c.y : (paper ? { kind: "sine", offset: 0, amplitude: 1, omega: 1, phase: 0 } : 0);
    const n = basisPoints.length;
    const mean = basisPoints.reduce((m, p) => [m[0] + p[0] / n, m[1] + p[1] / n], [0, 0]);
    this.centred = basisPoints.map((p) => [p[0] - mean[0], p[1] - mean[1]]);
  }

  get n() { return this.centred.length; }

  // [[x, y], …] at time t
  at(t) {
    const s = evaluate(this.scale, t);
    const theta = evaluate(this.rotation, t);
    const k = [s * Math.cos(theta), s * Math.sin(theta)];
    const c = [evaluate(this.cx, t), evaluate(this.cy, t)];
    return this.centred.map(([a, b]) => [c[0] + k[0] * a - k[1] * b, c[1] + k[0] * b + k[1] * a]);
  }
}

// ‖z − z_d‖ over all agents (the frames' "error").
export function formationError(z, desired) {
  let sum = 0;
  for (let i = 0; i < z.length; i++) {
    const dx = z[i][0] - desired[i][0];
    const dy = z[i][1] - desired[i][1];
    sum += dx * dx + dy * dy;
  }
  return Math.sqrt(sum);
}
