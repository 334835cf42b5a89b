#!/usr/bin/python3
"""The paper's scenario: six agents, the paper's transform (its eq (phi)),
a regular hexagon whose centroid moves along c(t) = t + i·sin t, with
collision avoidance (R = 1, r = 0.4), from six agents on a line below it.

  (a) constant scale s = 2 (hexagon of side 2);
  (b) a breathing hexagon s(t) = 2 + 0.8·sin t (side between 1.2 and 2.8,
      so the desired neighbours stay farther apart than R and avoidance
      does not fight the tracking once the formation is reached).

Prints the transform's analysis (leading principal minors of Φ⁻¹, which of
them vanish, the nested ordering), the stabilizer D with eig(DΦ⁻¹), and each
run's summary, every claim re-checked from the returned data.

Run:  examples/paper_hexagon.py [--server URL] [--svg OUT.svg]"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import (Client, Verdicts, cmat, cvec, det, fc, fn,  # noqa: E402
                    identity_residual, leading_minors, matmul, pair_distances, parser,
                    run_script, save_svg)

R, r = 1.0, 0.4          # detection and avoidance radii
DURATION = 20.0
SAMPLE = 0.05
TRACK = 1e-3             # "tracks" when the formation error is below this
S0, B, OMEGA = 2.0, 0.8, 1.0
MINOR_ZERO = 1e-10       # |det A_k| below this counts as vanishing (entries are O(1))

CENTROID = {"x": {"kind": "linear", "offset": 0, "rate": 1},            # Re c = t
            "y": {"kind": "sine", "amplitude": 1, "omega": 1}}          # Im c = sin t


def centroid(t):
    return complex(t, math.sin(t))


def analyse_transform(c, v):
    t = c.create_transform({"kind": "paper_hexagon"})
    phi, a = cmat(t["matrix"]), cmat(t["inverse"])
    n = t["n"]
    print("transform %s: kind %s, n = %d, condition number %s"
          % (t["id"], t["kind"], n, fn(t["condition_number"], 4)))
    print("  Φ (rows; real):")
    for row in phi:
        print("    [" + " ".join("%7.4f" % z.real for z in row) + "]")
    v.check("inverse", identity_residual(matmul(phi, a)) < 1e-12,
            "max |Φ·Φ⁻¹ − I| = %.1e (the server's inverse)" % identity_residual(matmul(phi, a)))

    server = cvec(t["leading_minors"])
    local = leading_minors(a)
    print("  leading principal minors det A_k of A = Φ⁻¹ (server | recomputed here):")
    for k, (m_s, m_l) in enumerate(zip(server, local), start=1):
        print("    k = %d: %-10s | %-10s%s" % (k, fc(m_s), fc(m_l),
                                              "   <- vanishes" if abs(m_l) < MINOR_ZERO else ""))
    vanish = [k for k, m in enumerate(local, start=1) if abs(m) < MINOR_ZERO]
    agree = max(abs(x - y) for x, y in zip(server, local))
    v.check("minors", agree < 1e-10 and t["leading_minors_vanish"] == bool(vanish),
            "server's minors agree to %.1e; leading_minors_vanish = %s, vanishing k = %s"
            % (agree, t["leading_minors_vanish"], vanish or "none"))
    order = t["nested_ordering"]
    nested = leading_minors(a, order)
    smallest = min(abs(m) for m in nested)
    v.check("nested ordering", smallest > MINOR_ZERO,
            "ordering %s: every leading minor of PAPᵀ nonzero (smallest |det| = %s), so a "
            "diagonal stabilizer exists (Ballantine) although the natural order fails"
            % (order, fn(smallest)))
    return t, a


def stabilize(c, v, t, a):
    # The server's defaults at rate 1, what a simulation computes for itself
    # (docs/stabilizers.md §5): the matched pairing σ, unpolished. Coordinate
    # k is driven by agent σ[k], so the construction works on PΦ⁻¹, whose row
    # k is row σ[k] of Φ⁻¹, and the loop's eigenvalues are those of DPΦ⁻¹.
    s = c.stabilize({"transform_id": t["id"], "rate": 1})
    d = cvec(s["d"])
    lam = cvec(s["eigenvalues"])
    sigma = s["pairing"]
    pa = [a[sigma[k]] for k in range(len(sigma))]
    print("stabilizer %s (rate 1, the defaults): field %s, pairing σ = %s, ordering %s"
          % (s["id"], "real" if s["real"] else "complex", sigma, s["ordering"]))
    print("  D = diag(" + ", ".join(fc(x) for x in d) + ")")
    print("  eig(DPΦ⁻¹) = " + ", ".join(fc(x) for x in sorted(lam, key=lambda z: (z.real, z.imag))))
    q = s["quality"]
    print("  transient peak max ‖e^{−Kt}‖ ∈ [%s, %s] at t = %s; LQ cost / optimum %s"
          % (fn(q["transient_peak"]["lower"], 4), fn(q["transient_peak"]["upper"], 4),
             fn(q["transient_peak"]["time"], 3), fn(q["lq_ratio"], 3)))
    cert = s.get("certificate", {})
    print("  min Re λ = %s, eigenvalue ratio ρ = min Re λ / max |λ| = %s, Lyapunov certificate: %s "
          "(residual %s)" % (fn(s["min_real_part"], 6), fn(s["eigenvalue_ratio"]), cert.get("certified"),
                             fn(cert.get("residual"))))
    min_re = min(z.real for z in lam)
    v.check("stabilizer", s["stable"] and min_re > 0 and abs(min_re - s["min_real_part"]) < 1e-9,
            "all %d eigenvalues of DPΦ⁻¹ in the open right half plane, min Re λ = %s"
            % (len(lam), fn(min_re, 6)))
    v.check("pairing", sorted(sigma) == list(range(len(sigma)))
            and all(abs(pa[k][k]) > MINOR_ZERO for k in range(len(sigma))),
            "σ = %s is a permutation and every diagonal entry (PΦ⁻¹)_kk = Φ⁻¹[σ_k][k] is nonzero"
            % sigma)
    # independent checks of the spectrum: its sum is trace(D·PA) = Σ d_k a_{σk,k},
    # its product det(D)·det(PA)
    tr = sum(d[i] * pa[i][i] for i in range(len(d)))
    dt = det(pa)
    for x in d:
        dt *= x
    prod = complex(1)
    for z in lam:
        prod *= z
    e_tr, e_det = abs(sum(lam) - tr) / abs(tr), abs(prod - dt) / abs(dt)
    v.check("spectrum", e_tr < 1e-9 and e_det < 1e-9,
            "Σλ = trace(DPΦ⁻¹) = %s (rel. diff %.1e), Πλ = det D·det PΦ⁻¹ = %s (rel. diff %.1e)"
            % (fc(tr), e_tr, fc(dt), e_det))
    order = s["ordering"]
    m = leading_minors(pa, order)
    pivots = [m[0]] + [m[k] / m[k - 1] for k in range(1, len(m))]
    signs = all((d[order[k]].real > 0) == (pivots[k].real > 0) for k in range(len(m)))
    if s["real"]:
        v.check("pivot signs", signs,
                "sign(d) follows the pivots s_k = det A_k / det A_(k−1) of A = PΦ⁻¹ in the "
                "ordering used (docs/mathematics.md §3): %s"
                % ", ".join("%+.3g" % p.real for p in pivots))
    return s


def run(c, v, t, s, label, formation, scale_of, svg=None):
    basis = cvec(c.create_formation(formation)["basis_points"])
    start = [[1.5 * i - 3.75, -4.0] for i in range(len(basis))]
    body = {"transform_id": t["id"], "stabilizer_id": s["id"], "formation": formation,
            "avoidance": {"detection_radius": R, "avoidance_radius": r},
            "initial": {"positions": start}, "duration": DURATION, "sample_interval": SAMPLE}
    doc = c.simulate(body)
    sm = doc["summary"]
    traj = c.trajectory(doc["id"])
    print()
    print("run (%s) %s: status %s, %d samples, %d steps (%d rejected, %d at the barrier), "
          "wall %s ms" % (label, doc["id"], doc["status"], doc["samples"], sm["steps"],
                          sm["rejected_steps"], sm["barrier_rejections"], fn(sm["wall_time_ms"])))
    errors = traj["error"]
    peak = max(range(len(errors)), key=lambda k: errors[k])
    print("  formation error ‖z − z_d‖: start %s, peak %s at t = %s (%s× the start), final %s, "
          "tail (max over last 10%%) %s, settling time %s s"
          % (fn(errors[0]), fn(errors[peak]), fn(traj["t"][peak]), fn(errors[peak] / errors[0], 2),
             fn(sm["final_error"]), fn(sm["tail_error"]), fn(sm["settling_time"])))
    print("  min distance %s at t = %s (r = %s, R = %s); collisions %d; avoidance events %d"
          % (fn(sm["min_distance"], 4), fn(sm["min_distance_time"]), r, R, sm["collisions"],
             sm["avoidance_events"]))
    if sm.get("warnings"):
        print("  warnings: " + "; ".join(sm["warnings"]))
    if sm.get("off_goal"):
        print("  off goal: %s" % sm["off_goal"])

    t_end = traj["t"][-1]
    z_end = cvec(traj["z"][-1])
    mean = sum(z_end) / len(z_end)
    gap = abs(mean - centroid(t_end))
    side = min(pair_distances(z_end))
    want = scale_of(t_end) * min(pair_distances(basis))
    print("  at t = %s: centroid of the agents %s, c(t) = %s (off by %.1e); nearest neighbours "
          "%s apart, the desired side s(t) = %s" % (fn(t_end, 4), fc(mean), fc(centroid(t_end)),
                                                    gap, fn(side, 6), fn(want, 6)))
    v.check(label + " completed", doc["status"] == "completed" and abs(t_end - DURATION) < 1e-9,
            "status %s, last sample at t = %s" % (doc["status"], fn(t_end, 4)))
    v.check(label + " no collision", sm["collisions"] == 0 and sm["min_distance"] > r,
            "min distance %s > r = %s, %d collisions" % (fn(sm["min_distance"], 4), r,
                                                         sm["collisions"]))
    v.check(label + " tracks", sm["final_error"] < TRACK and sm["tail_error"] < TRACK
            and gap < TRACK and abs(side - want) < TRACK,
            "error %s < %s at t = %s (max %s over the last 10%%), centroid and side match"
            % (fn(sm["final_error"], 2), TRACK, fn(t_end, 3), fn(sm["tail_error"], 2)))
    if svg:
        save_svg(c, doc["id"], svg)
    return doc


def main(argv=None):
    args = parser(__doc__.split("\n")[0]).parse_args(argv)
    c = Client(args.server)
    v = Verdicts()
    t, a = analyse_transform(c, v)
    print()
    s = stabilize(c, v, t, a)

    hexagon = {"kind": "regular_polygon", "n": t["n"], "side": 1}
    basis_gap = min(pair_distances(cvec(c.create_formation({"shape": hexagon})["basis_points"])))
    # (b)'s scale stays in [S0 − B, S0 + B]; its desired neighbour distance must stay > R > r
    low = (S0 - abs(B)) * basis_gap
    print()
    print("breathing hexagon s(t) = %s + %s·sin(%s t): nearest desired neighbours at least %s "
          "apart (R = %s, r = %s)" % (S0, B, OMEGA, fn(low), R, r))
    v.check("scale choice", S0 - abs(B) > 0 and low > R > r,
            "s(t) ≥ %s > 0 and the desired side ≥ %s > R" % (fn(S0 - abs(B)), fn(low)))

    svg_a = svg_b = None
    if args.svg:
        stem, ext = os.path.splitext(args.svg)
        svg_a, svg_b = args.svg, stem + "_scaled" + (ext or ".svg")
    run(c, v, t, s, "a: s = %g" % S0,
        {"shape": hexagon, "scale": S0, "centroid": CENTROID}, lambda _t: S0, svg_a)
    run(c, v, t, s, "b: s = %g+%g sin %gt" % (S0, B, OMEGA),
        {"shape": hexagon, "scale": {"kind": "sine", "offset": S0, "amplitude": B,
                                     "omega": OMEGA},
         "centroid": CENTROID},
        lambda tt: S0 + B * math.sin(OMEGA * tt), svg_b)
    return v


if __name__ == "__main__":
    sys.exit(run_script(main))
