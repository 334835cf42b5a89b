#!/usr/bin/python3
"""Swap through the centre: the agents start on a circle, each at the
antipode of its goal in a fixed regular polygon, so every straight path
would cross the centre. Run once without collision avoidance (collisions
counted at the avoidance radius r) and once with it (R, r), and print what
avoidance prevents and what it costs.

Default: the paper's 6-agent transform, hexagon of side 2, R = 1, r = 0.4.
--n N uses the Jacobi transform of N unit masses, last agent first (README:
each coordinate driven by the agent it introduces).

Run:  examples/swap_through_centre.py [--server URL] [--n N] [--svg OUT.svg]"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import Client, Verdicts, cvec, fn, parser, run_script, save_svg  # noqa: E402

R, r = 1.0, 0.4
SIDE = 2.0
DURATION = 15.0
SAMPLE = 0.05
TRACK = 1e-3


def describe(label, doc, traj):
    sm = doc["summary"]
    zs = [cvec(row) for row in traj["z"]]
    n = len(zs[0])
    # how close each agent's sampled path comes to the centre (the origin)
    nearest = [min(abs(z[i]) for z in zs) for i in range(n)]
    sampled = min(d for d in traj["min_distance"] if d is not None)
    print("run %s %s: status %s, %d steps (%d rejected, %d at the barrier), wall %s ms"
          % (label, doc["id"], doc["status"], sm["steps"], sm["rejected_steps"],
             sm["barrier_rejections"], fn(sm["wall_time_ms"])))
    print("  paths: each agent's closest approach to the centre %s (circle radius %s)"
          % (", ".join(fn(x, 2) for x in nearest), fn(abs(zs[0][0]), 3)))
    print("  min distance %s at t = %s (every step's closest approach; the %s s samples alone "
          "show %s), r = %s" % (fn(sm["min_distance"], 4), fn(sm["min_distance_time"], 3), SAMPLE,
                                fn(sampled, 4), r))
    print("  collisions %d, avoidance events %d" % (sm["collisions"], sm["avoidance_events"]))
    print("  error: final %s, tail %s, settling time %s s"
          % (fn(sm["final_error"]), fn(sm["tail_error"]), fn(sm["settling_time"])))
    for w in sm.get("warnings", []):
        print("  warning: " + w)
    for o in sm.get("off_goal", []):
        print("  off goal: agent %s at %s: %s" % (o["agent"], fn(o["distance"]), o["reason"]))
    return sm, nearest


def main(argv=None):
    p = parser(__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=0,
                   help="Jacobi transform of N agents (last agent first) instead of the paper's")
    args = p.parse_args(argv)
    c = Client(args.server)
    v = Verdicts()

    if args.n:
        n = args.n
        spec = {"kind": "jacobi", "n": n, "order": [n - 1] + list(range(n - 1))}
    else:
        spec = {"kind": "paper_hexagon"}
    t = c.create_transform(spec)
    n = t["n"]
    f = c.create_formation({"shape": {"kind": "regular_polygon", "n": n, "side": SIDE}})
    goal = cvec(f["positions_at_0"])
    start = [-g for g in goal]
    radius = max(abs(g) for g in goal)
    print("transform %s (%s, n = %d); formation %s: regular %d-gon of side %s, radius %s, fixed "
          "at the origin" % (t["id"], t["kind"], n, f["id"], n, SIDE, fn(radius, 4)))
    print("start: every agent at the antipode of its goal (z_i(0) = −z_d,i), %s from it"
          % fn(2 * radius, 4))

    base = {"transform_id": t["id"], "formation_id": f["id"],
            "initial": {"positions": [[z.real, z.imag] for z in start]},
            "duration": DURATION, "sample_interval": SAMPLE}
    without = c.simulate(dict(base, collision_radius=r))
    with_ = c.simulate(dict(base, avoidance={"detection_radius": R, "avoidance_radius": r}))
    print()
    a, nearest = describe("without avoidance", without, c.trajectory(without["id"]))
    print()
    b, _ = describe("with avoidance R = %s, r = %s" % (R, r), with_, c.trajectory(with_["id"]))
    print()

    v.check("without avoidance collides", a["collisions"] > 0 and a["min_distance"] <= r,
            "%d collisions, min distance %s ≤ r = %s"
            % (a["collisions"], fn(a["min_distance"], 3), r))
    v.check("with avoidance no collision", b["collisions"] == 0 and b["min_distance"] > r,
            "0 collisions, min distance %s > r = %s (%d avoidance events)"
            % (fn(b["min_distance"], 3), r, b["avoidance_events"]))
    v.check("with avoidance converges", with_["status"] == "completed"
            and b["final_error"] < TRACK and b["settling_time"] is not None,
            "error %s < %s at t = %s, settled at %s s" % (fn(b["final_error"], 2), TRACK, DURATION,
                                                          fn(b["settling_time"])))
    curved = [i for i, x in enumerate(nearest) if x > 0.05 * radius]
    if curved:
        print("without avoidance %d of %d paths miss the centre by more than 5%% of the radius: "
              "e(t) = exp(−Φ⁻¹D t) e(0), and e(0) = −2 z_d(0) is not an eigenvector of Φ⁻¹D, so "
              "its modes decay at different rates and the paths bend away from the straight "
              "lines −z_d,i -> z_d,i" % (len(curved), n))
    print("cost of avoidance: settling %s s -> %s s, final error %s -> %s, steps %d -> %d "
          "(%d -> %d rejected)" % (fn(a["settling_time"]), fn(b["settling_time"]),
                                   fn(a["final_error"]), fn(b["final_error"]), a["steps"],
                                   b["steps"], a["rejected_steps"], b["rejected_steps"]))
    if args.svg:
        stem, ext = os.path.splitext(args.svg)
        save_svg(c, without["id"], stem + "_without" + (ext or ".svg"))
        save_svg(c, with_["id"], args.svg)
    return v


if __name__ == "__main__":
    sys.exit(run_script(main))
