// The analysis of Φ⁻¹ (POST /api/v1/transforms) and the stabilizer found
// (POST /api/v1/stabilizers), as tables.
import { format, formatReal } from "./complex.js";

function table(caption, head, rows, testid) {
  const t = document.createElement("table");
  if (testid) t.dataset.testid = testid;
  const c = t.createCaption();
  c.textContent = caption;
  const h = t.createTHead().insertRow();
  for (const text of head) {
    const th = document.createElement("th");
    th.scope = "col";
    th.textContent = text;
    h.appendChild(th);
  }
  const body = t.createTBody();
  for (const row of rows) {
    const r = body.insertRow();
    for (const cell of row) {
      const td = r.insertCell();
      if (cell instanceof Node) td.appendChild(cell);
      else td.textContent = cell;
    }
  }
  return t;
}

function facts(pairs, testid) {
  const dl = document.createElement("dl");
  dl.className = "facts";
  if (testid) dl.dataset.testid = testid;
  for (const [k, v, id] of pairs) {
    const dt = document.createElement("dt");
    dt.textContent = k;
    const dd = document.createElement("dd");
    dd.textContent = v;
    if (id) dd.dataset.testid = id;
    dl.append(dt, dd);
  }
  return dl;
}

const tiny = (z) => Math.hypot(z[0], z[1]) < 1e-12;

// The matched pairing σ of the analysis and the smallest diagonal entry of
// PΦ⁻¹ with it and with the given pairing (relative to max |Φ⁻¹|); none for a
// transform stored before the analysis had them.
function pairingFacts(p) {
  if (!p) return [];
  const smallest = (v) => (v === 0 ? "0 (a zero on the diagonal)" : formatReal(v));
  return [
    ["matched pairing σ", p.matched ? p.matched.join(" ") : "none (Φ⁻¹ is singular by its zeros)", "matched-pairing"],
    ["smallest |diagonal| / max |Φ⁻¹|: given, matched",
      `${smallest(p.smallest_diagonal.given)}, ${smallest(p.smallest_diagonal.matched)}`, "pairing-diagonal"],
  ];
}

export function showTransform(container, t) {
  container.textContent = "";
  container.appendChild(facts([
    ["transform", `${t.kind}${t.name ? ` (${t.name})` : ""}, id ${t.id}`],
    ["n", String(t.n), "transform-n-value"],
    ["condition number of Φ", formatReal(t.condition_number), "condition-number"],
    ["leading minors vanish", t.leading_minors_vanish ? "yes: a nested ordering of nonzero principal minors is used" : "no"],
    ["nested ordering", (t.nested_ordering || []).join(" ")],
    ...pairingFacts(t.pairing),
  ], "transform-facts"));
  container.appendChild(table("Leading principal minors det A_k of A = Φ⁻¹", ["k", "det A_k"],
    (t.leading_minors || []).map((z, k) => [String(k + 1), tiny(z) ? `${format(z)} (vanishes)` : format(z)]),
    "leading-minors"));
  container.appendChild(table("Eigenvalues of Φ⁻¹", ["#", "λ"],
    (t.eigenvalues || []).map((z, k) => [String(k + 1), format(z)]), "phi-eigenvalues"));
}

// The quality report's lines (docs/stabilizers.md); none without a report.
function qualityFacts(q) {
  if (!q) return [];
  const peak = q.transient_peak || {};
  const orReason = (x, reason) => (x === null || x === undefined ? reason || "—" : formatReal(x));
  return [
    ["decay rate (certified)", `${formatReal(q.decay_rate)} (${orReason(q.certified_decay_rate)})`],
    ["transient peak max ‖e^{−Kt}‖", `${formatReal(peak.lower)} … ${orReason(peak.upper)} at t = ${formatReal(peak.time)}`,
      "transient-peak"],
    ["LQ cost / optimum", `${orReason(q.lq_cost)} / ${formatReal(q.lq_optimum)} = ${orReason(q.lq_ratio)}`, "lq-ratio"],
    ["stability radius (of ‖K‖)", `${formatReal(q.stability_radius)} (${formatReal(q.relative_stability_radius)})`],
    ["delay margin", orReason(q.delay_margin, q.delay_margin_reason)],
    ["sampling limit", orReason(q.sampling_limit, q.sampling_limit_reason)],
    ["gain ‖K‖, spread of |d|", `${formatReal(q.gain_norm)}, ${orReason(q.gain_spread)}`],
  ];
}

export function showStabilizer(container, s) {
  container.textContent = "";
  const status = document.createElement("p");
  status.className = s.stable ? "verdict ok" : "verdict bad";
  status.dataset.testid = "stable";
  status.textContent = s.stable ? "Stable: every eigenvalue of DPΦ⁻¹ (P the pairing σ) has Re λ > 0"
    : "Not stable: some eigenvalue of DPΦ⁻¹ (P the pairing σ) has Re λ ≤ 0";
  container.appendChild(status);
  const cert = s.certificate || {};
  const list = [
    ["id", s.id],
    ["dynamics", s.dynamics],
    ["field", s.real ? "real" : "complex"],
    ...(s.dynamics === "double"
      ? [["min Re σ, σ = eig(D₁Φ⁻¹)", formatReal(s.sigma_min_real_part), "min-real-part"],
        ["eigenvalue ratio of σ", formatReal(s.sigma_eigenvalue_ratio)]]
      : [["min Re λ", formatReal(s.min_real_part), "min-real-part"],
        ["eigenvalue ratio ρ = min Re λ / max |λ|", formatReal(s.eigenvalue_ratio)]]),
    ["Lyapunov certificate", cert.certified ? `yes (‖E‖ = ${formatReal(cert.residual)})` : "no"],
    ["ordering", (s.ordering || []).join(" ")],
    ["pairing σ (coordinate k by agent σ[k])", (s.pairing || []).join(" "), "pairing-shown"],
    ["objective", s.objective || "margin"],
    ...qualityFacts(s.quality),
  ];
  if (s.dynamics === "double") {
    list.push(["γ", formatReal(s.gamma)], ["γ_min", formatReal(s.gamma_min)],
      ["decay rate", formatReal(s.decay_rate)]);
  }
  container.appendChild(facts(list, "stabilizer-facts"));
  const head = s.d2 ? ["i", "d_i", "D₂ d_i"] : ["i", "d_i"];
  container.appendChild(table("D = diag(d)", head,
    (s.d || []).map((z, i) => [String(i), format(z), ...(s.d2 ? [format(s.d2[i])] : [])]), "d-table"));
  const eig = table("Eigenvalues of DPΦ⁻¹", ["#", "λ"],
    (s.eigenvalues || []).map((z, k) => [String(k + 1), format(z)]), "dphi-eigenvalues");
  (s.eigenvalues || []).forEach((z, k) => {
    const row = eig.tBodies[0].rows[k];
    row.dataset.re = z[0];
    row.dataset.im = z[1];
  });
  container.appendChild(eig);
}
