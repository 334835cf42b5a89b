#!/usr/bin/python3
"""Four stabilizers of Jacobi n = 12 at rate 1, and how far each lets an
initial error grow: the given pairing polished (the paper's law with its
eigenvalue ratio maximised), and the matched pairing with the margin (the
server's default), lq and transient objectives. Prints each quality report,
checks the server's transient curve against the report and against an
independent check of its start, and with --svg saves the server's drawing
of the four curves (docs/stabilizers.md §6).

Run:  examples/compare_transients.py [--server URL] [--svg OUT.svg]"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import Client, Verdicts, cmat, cvec, fn, parser, run_script  # noqa: E402

N = 12
DESIGNS = [
    ("given, margin, polished", {"pairing": "given", "polish": True}),
    ("matched, margin (the default)", {}),
    ("matched, lq", {"objective": "lq"}),
    ("matched, transient", {"objective": "transient"}),
]


def main(argv=None):
    args = parser(__doc__.split("\n")[0]).parse_args(argv)
    c = Client(args.server)
    v = Verdicts()
    t = c.create_transform({"kind": "jacobi", "n": N})
    a = cmat(t["inverse"])
    found = []
    for label, extra in DESIGNS:
        s = c.stabilize(dict({"transform_id": t["id"], "rate": 1}, **extra))
        q = s["quality"]
        peak = q["transient_peak"]
        curve = c.transient(s["id"])
        print("%s: %s, pairing %s" % (label, s["id"], s["pairing"]))
        print("  decay rate %s, transient peak in [%s, %s] at t = %s, LQ cost / optimum %s, "
              "stability radius / ||K|| %s"
              % (fn(q["decay_rate"], 4), fn(peak["lower"], 4), fn(peak["upper"], 4),
                 fn(peak["time"], 3), fn(q["lq_ratio"], 3), fn(q["relative_stability_radius"], 3)))
        grid = curve["grid_peak"]["value"]
        print("  transient curve: %d points to t = %s, grid peak %s at t = %s"
              % (curve["points"], fn(curve["horizon"], 3), fn(grid, 4),
                 fn(curve["grid_peak"]["time"], 3)))
        v.check(label + ": curve under the peak", grid <= peak["upper"] * (1 + 1e-9)
                and grid >= 0.9 * peak["lower"],
                "grid peak %s within [0.9 x %s, %s]" % (fn(grid, 4), fn(peak["lower"], 4),
                                                       fn(peak["upper"], 4)))
        # the curve starts at ||e^0|| = 1, and /gain's K_z is inv(Phi) D P
        # rebuilt here from the transform, d and sigma: column sigma[k] of
        # K_z is d_k times column k of inv(Phi).
        gain = cmat(c.gain(s["id"])["gain_z"])
        d, sigma = cvec(s["d"]), s["pairing"]
        rebuilt = max(abs(gain[i][sigma[k]] - a[i][k] * d[k]) for i in range(N) for k in range(N))
        v.check(label + ": gain", curve["norms"][0] == 1.0 and rebuilt < 1e-12,
                "||e^0|| = 1 and K_z = inv(Phi) D P rebuilt here to %.1e" % rebuilt)
        found.append((label, s, grid))
    given, default = found[0][2], found[1][2]
    v.check("matched below given", default < given / 3,
            "the default's transient peak %s against the given pairing's %s"
            % (fn(default, 4), fn(given, 4)))
    if args.svg:
        svg = c.transient_svg(found[0][1]["id"], compare=[s["id"] for _, s, _ in found[1:]])
        folder = os.path.dirname(os.path.abspath(args.svg))
        os.makedirs(folder, exist_ok=True)
        with open(args.svg, "w", encoding="utf-8") as f:
            f.write(svg)
        print("transient curves saved to %s (%d bytes)" % (args.svg, len(svg)))
    return v


if __name__ == "__main__":
    sys.exit(run_script(main))
