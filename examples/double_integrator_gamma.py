#!/usr/bin/python3
"""Double integrator, D₂ = γD₁: stable iff γ > γ_min (docs/mathematics.md §3), shown on
the paper's 6-agent transform just above (1.1·γ_min) and just below
(0.9·γ_min) the bound.

γ_min comes from the server (the stabilizer for "dynamics": "double", rate 1,
unpolished, as a simulation computes it) and is recomputed here from
σ = eig(D₁Φ⁻¹). Above the bound the server simulates the run (no avoidance:
the linear closed loop alone, so the error decays at the rate the server's
closed-loop eigenvalues predict). Below it the server refuses to compute a
stabilizer or a simulation with that γ (gamma-too-small); its verify endpoint
shows the closed-loop eigenvalues in the right half plane, and a simulation
given the gains explicitly ("d" and "gamma": run as given, stable or not)
shows the error growing at their rate. The error dynamics
ë = −Φ⁻¹D₁e − Φ⁻¹D₂ė integrated here (RK4, with the server's D₁, D₂ and Φ⁻¹)
reproduce both runs.

Run:  examples/double_integrator_gamma.py [--server URL] [--svg OUT.svg]"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import (Client, FormationError, Verdicts, cmat, cvec, fc, fn,  # noqa: E402
                    norm, parser, problem_slug, quadratic_roots, run_script, save_svg)

DURATION = 80.0
SAMPLE = 0.1
STEP = 0.01              # RK4 step of the local integration (SAMPLE / 10)
FORMATION = {"shape": {"kind": "regular_polygon", "n": 6, "side": 1}, "scale": 2,
             "centroid": {"x": {"kind": "linear", "rate": 1},
                          "y": {"kind": "sine", "amplitude": 1, "omega": 1}}}
C_DOT_0 = complex(1, 1)  # ċ(0) of that centroid; s constant, no rotation: ż_d,i(0) = ċ(0)


def gamma_min_of(sigma):
    """docs/mathematics.md §3: γ_min = max |Im σ| / (|σ| √Re σ) (∞ if some Re σ ≤ 0)."""
    if any(s.real <= 0 for s in sigma):
        return math.inf
    return max(abs(s.imag) / (abs(s) * math.sqrt(s.real)) for s in sigma)


def predicted_roots(sigma, gamma):
    """The 2n closed-loop eigenvalues: roots of λ² + γσλ + σ for every σ."""
    return [x for s in sigma for x in quadratic_roots(gamma * s, s)]


def integrate_error(a, d1, d2, sigma, e0, v0, duration, step, every):
    """‖e(t)‖ every `every` steps for ë = −A D₁ P e − A D₂ P ė (A = Φ⁻¹,
    (Pe)_k = e_σ(k): coordinate k driven by agent σ[k]), RK4."""
    n = len(e0)

    def f(e, v):
        acc = [-sum(a[i][k] * (d1[k] * e[sigma[k]] + d2[k] * v[sigma[k]]) for k in range(n))
               for i in range(n)]
        return v, acc

    e, v = e0[:], v0[:]
    out = [norm(e)]
    for k in range(1, int(round(duration / step)) + 1):
        k1e, k1v = f(e, v)
        k2e, k2v = f([x + 0.5 * step * y for x, y in zip(e, k1e)],
                     [x + 0.5 * step * y for x, y in zip(v, k1v)])
        k3e, k3v = f([x + 0.5 * step * y for x, y in zip(e, k2e)],
                     [x + 0.5 * step * y for x, y in zip(v, k2v)])
        k4e, k4v = f([x + step * y for x, y in zip(e, k3e)], [x + step * y for x, y in zip(v, k3v)])
        e = [x + step / 6 * (p + 2 * q + 2 * r_ + s) for x, p, q, r_, s in zip(e, k1e, k2e, k3e, k4e)]
        v = [x + step / 6 * (p + 2 * q + 2 * r_ + s) for x, p, q, r_, s in zip(v, k1v, k2v, k3v, k4v)]
        if k % every == 0:
            out.append(norm(e))
    return out


def fitted_rate(times, errors):
    """Least-squares slope of log ‖e‖ over the second half of the run."""
    pts = [(t, math.log(e)) for t, e in zip(times, errors) if t >= times[-1] / 2 and e > 0]
    mt = sum(t for t, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    return (sum((t - mt) * (y - my) for t, y in pts) / sum((t - mt) ** 2 for t, _ in pts))


def show_errors(label, times, errors):
    marks = [k for k, t in enumerate(times) if abs(t / 20 - round(t / 20)) < 1e-9]
    print("  %s ‖z − z_d‖: %s" % (label, ", ".join("t=%g: %s" % (times[k], fn(errors[k]))
                                                   for k in marks)))


def refusal(label, call):
    """The FormationError that call() raised (printed), or None if it ran."""
    try:
        call()
    except FormationError as e:
        print("  %s: %s %s (%s): %s" % (label, e.status, e.title, problem_slug(e), e.detail))
        return e
    return None


def main(argv=None):
    args = parser(__doc__.split("\n")[0]).parse_args(argv)
    c = Client(args.server)
    v = Verdicts()

    t = c.create_transform({"kind": "paper_hexagon"})
    a = cmat(t["inverse"])
    request = {"transform_id": t["id"], "dynamics": "double", "rate": 1, "polish": False}
    s = c.stabilize(request)
    d1 = cvec(s["d"])
    sigma = cvec(s["eigenvalues"])
    gmin = s["gamma_min"]
    print("transform %s (paper_hexagon); double-integrator stabilizer %s (rate 1, unpolished, "
          "pairing σ = %s)" % (t["id"], s["id"], s["pairing"]))
    print("  D1 = diag(" + ", ".join(fc(x) for x in d1) + ")")
    print("  σ = eig(D1PΦ⁻¹) = " + ", ".join(fc(x) for x in sorted(sigma, key=abs)))
    print("  server: γ_min = %s, its default γ = %s (decay rate %s)"
          % (fn(gmin, 6), fn(s["gamma"], 6), fn(s["decay_rate"], 4)))
    mine = gamma_min_of(sigma)
    v.check("gamma_min", abs(mine - gmin) <= 1e-9 * gmin,
            "max |Im σ| / (|σ| √Re σ) over the server's σ = %s, the server's γ_min = %s"
            % (fn(mine, 10), fn(gmin, 10)))

    g_hi, g_lo = 1.1 * gmin, 0.9 * gmin
    print()
    print("γ = 1.1·γ_min = %s" % fn(g_hi, 6))
    hi = c.stabilize(dict(request, gamma=g_hi))
    lam = cvec(hi["closed_loop_eigenvalues"])
    pred = predicted_roots(sigma, g_hi)
    worst = max(x.real for x in lam)
    print("  stabilizer %s: stable %s, decay rate %s, slowest closed-loop eigenvalues %s"
          % (hi["id"], hi["stable"], fn(hi["decay_rate"], 4),
             ", ".join(fc(x) for x in lam if abs(x.real - worst) < 1e-9)))
    v.check("above: same D1", max(abs(x - y) for x, y in zip(cvec(hi["d"]), d1)) < 1e-12,
            "the stabilizer with γ given keeps the D1 that γ_min was computed for")
    v.check("above: stable", hi["stable"] and worst < 0
            and abs(max(x.real for x in pred) - worst) < 1e-9 and abs(hi["decay_rate"] + worst) < 1e-9,
            "max Re λ = %s < 0; the roots of λ² + γσλ + σ computed here give %s"
            % (fn(worst, 6), fn(max(x.real for x in pred), 6)))

    print()
    print("γ = 0.9·γ_min = %s" % fn(g_lo, 6))
    refused = refusal("stabilizer", lambda: c.stabilize(dict(request, gamma=g_lo)))
    v.check("below: stabilizer refused", refused is not None and refused.status == 422
            and problem_slug(refused) == "gamma-too-small",
            "422 gamma-too-small" if refused else "the server accepted γ below γ_min")
    lo = c.verify({"transform_id": t["id"], "dynamics": "double", "d": s["d"], "gamma": g_lo,
                   "pairing": s["pairing"]})
    lam_lo = cvec(lo["closed_loop_eigenvalues"])
    bad = [x for x in lam_lo if x.real >= 0]
    pred_lo = max(x.real for x in predicted_roots(sigma, g_lo))
    print("  verify: stable %s, decay rate %s, closed-loop eigenvalues with Re ≥ 0: %s"
          % (lo["stable"], fn(lo["decay_rate"], 4), ", ".join(fc(x) for x in bad) or "none"))
    v.check("below: verify unstable", not lo["stable"] and bad
            and abs(max(x.real for x in lam_lo) - pred_lo) < 1e-9,
            "%d eigenvalues with Re ≥ 0, max Re λ = %s (roots computed here: %s)"
            % (len(bad), fn(max(x.real for x in lam_lo), 6), fn(pred_lo, 6)))

    # the runs: six agents on a line below the moving hexagon, at rest
    f = c.create_formation(FORMATION)
    z0 = [complex(1.5 * i - 3.75, -4.0) for i in range(6)]
    run = {"transform_id": t["id"], "formation": FORMATION, "dynamics": "double", "rate": 1,
           "initial": {"positions": [[z.real, z.imag] for z in z0],
                       "velocities": [[0, 0]] * 6},
           "duration": DURATION, "sample_interval": SAMPLE}
    e0 = [z - cx for z, cx in zip(z0, cvec(f["positions_at_0"]))]
    v0 = [-C_DOT_0] * 6
    every = int(round(SAMPLE / STEP))

    print()
    print("simulation, γ = 1.1·γ_min, no avoidance, %g s:" % DURATION)
    doc = c.simulate(dict(run, gamma=g_hi))
    sm = doc["summary"]
    traj = c.trajectory(doc["id"])
    times, errors = traj["t"], traj["error"]
    used1, used2 = cvec(doc["request"]["d"]), cvec(doc["request"]["d2"])
    print("  %s: status %s, %d steps, final error %s, settling time %s"
          % (doc["id"], doc["status"], sm["steps"], fn(sm["final_error"]),
             "not reached" if sm["settling_time"] is None else fn(sm["settling_time"]) + " s"))
    show_errors("server's", times, errors)
    rate = fitted_rate(times, errors)
    print("  fitted decay of ‖z − z_d‖ over t ∈ [%g, %g]: e^(%s t); predicted e^(−%s t)"
          % (DURATION / 2, DURATION, fn(rate, 4), fn(hi["decay_rate"], 4)))
    v.check("above: run gains", max(abs(x - y) for x, y in zip(used1, d1)) < 1e-12
            and max(abs(y - g_hi * x) for x, y in zip(used1, used2)) < 1e-9 * max(map(abs, used2)),
            "the run used D1 and D2 = γ·D1 with γ = %s" % fn(g_hi, 6))
    v.check("above: error decays", doc["status"] == "completed" and errors[-1] < errors[0]
            and abs(-rate - hi["decay_rate"]) < 0.2 * hi["decay_rate"],
            "‖e‖ %s -> %s, decay rate %s vs the eigenvalues' %s (within 20%%)"
            % (fn(errors[0]), fn(errors[-1]), fn(-rate, 3), fn(hi["decay_rate"], 3)))
    print("  (barely damped this close to the bound: the server's default γ = %s decays at %s)"
          % (fn(s["gamma"], 4), fn(s["decay_rate"], 3)))
    local = integrate_error(a, used1, used2, doc["request"].get("pairing", list(range(6))), e0, v0,
                            DURATION, STEP,
                            every)
    diff = max(abs(x - y) for x, y in zip(local, errors)) / max(errors)
    v.check("above: independent integration", len(local) == len(errors) and diff < 1e-4,
            "RK4 here (dt %g) of the linear error dynamics matches the server's ‖e(t)‖ to %.1e "
            "(relative to max ‖e‖)" % (STEP, diff))
    if args.svg:
        save_svg(c, doc["id"], args.svg)

    print()
    print("simulation, γ = 0.9·γ_min:")
    refused = refusal("server", lambda: c.simulate(dict(run, gamma=g_lo)))
    v.check("below: simulation refused", refused is not None and problem_slug(refused)
            == "gamma-too-small", "422 gamma-too-small" if refused else "it ran")
    explicit = dict(run, d=s["d"], gamma=g_lo, pairing=s["pairing"])
    del explicit["rate"]
    doc_lo = c.simulate(explicit)
    traj_lo = c.trajectory(doc_lo["id"])
    grown = traj_lo["error"]
    print("  with the gains given (d, γ): %s, status %s, recorded stable: %s"
          % (doc_lo["id"], doc_lo["status"], doc_lo["request"]["stable"]))
    show_errors("server's", traj_lo["t"], grown)
    local_lo = integrate_error(a, d1, cvec(lo["d2"]), s["pairing"], e0, v0, DURATION, STEP, every)
    diff_lo = max(abs(x - y) for x, y in zip(local_lo, grown)) / max(grown)
    v.check("below: independent integration", len(local_lo) == len(grown) and diff_lo < 1e-4
            and doc_lo["request"]["stable"] is False,
            "RK4 here matches the server's growing ‖e(t)‖ to %.1e (relative to max ‖e‖)" % diff_lo)
    rate_lo = fitted_rate(traj_lo["t"], grown)
    worst_lo = max(x.real for x in lam_lo)
    print("  fitted growth over t ∈ [%g, %g]: e^(%s t); the verify eigenvalues predict e^(%s t)"
          % (DURATION / 2, DURATION, fn(rate_lo, 4), fn(worst_lo, 4)))
    v.check("below: error grows", grown[-1] > grown[len(grown) // 2] > 0
            and abs(rate_lo - worst_lo) < 0.2 * worst_lo,
            "‖e‖ %s at t=%g -> %s at t=%g, growth rate %s vs max Re λ = %s (within 20%%)"
            % (fn(grown[len(grown) // 2]), DURATION / 2, fn(grown[-1]), DURATION, fn(rate_lo, 3),
               fn(worst_lo, 3)))
    return v


if __name__ == "__main__":
    sys.exit(run_script(main))
