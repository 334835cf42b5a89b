#!/usr/bin/python3
"""Runs every example against a formation-server of its own (port 0, a
temporary data directory) and fails when any verdict fails.

Run:  examples/run_all.py PATH/TO/formation-server
      (e.g. build/dev/server/formation-server; exit 0 when every verdict passed)

Each example's main() is called in this process (its verdicts checked one by
one), then each script is run once more as a user runs it, and its exit code
checked. The plot of example 1 is fetched into a temporary file and checked to
be SVG."""
import importlib
import os
import subprocess
import sys
import tempfile
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
EXAMPLES = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(EXAMPLES)
sys.path.insert(0, EXAMPLES)
sys.path.insert(0, os.path.join(REPO, "tests", "integration"))

from server_process import Server  # noqa: E402

# (module, extra arguments)
RUNS = [
    ("paper_hexagon", []),
    ("swap_through_centre", []),
    ("swap_through_centre", ["--n", "8"]),
    ("double_integrator_gamma", []),
    ("compare_transients", []),
]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    binary = os.path.abspath(sys.argv[1])
    failures = []
    with tempfile.TemporaryDirectory(prefix="formation-examples-") as scratch, \
            Server(binary) as server:
        print("server %s at %s" % (binary, server.base))
        for name, extra in RUNS:
            argv = ["--server", server.base] + extra
            svg = None
            if name == "paper_hexagon":
                svg = os.path.join(scratch, "paper_hexagon.svg")
                argv += ["--svg", svg]
            title = " ".join([name] + extra)
            print("\n==== %s (main)" % title)
            started = time.monotonic()
            try:
                verdicts = importlib.import_module(name).main(argv)
            except Exception as exc:  # an example that breaks is a failure, not a crash of the run
                failures.append("%s: %s: %s" % (title, type(exc).__name__, exc))
                print("  EXCEPTION %s: %s" % (type(exc).__name__, exc))
                continue
            elapsed = time.monotonic() - started
            if not verdicts:
                failures.append("%s: no verdicts" % title)
            for v in verdicts:
                if not v.ok:
                    failures.append("%s: %r" % (title, v))
            print("==== %s: %d verdicts, %d failed, %.1f s"
                  % (title, len(verdicts), sum(not v.ok for v in verdicts), elapsed))
            if svg is not None:
                if os.path.exists(svg):
                    with open(svg, encoding="utf-8") as f:
                        head = f.read(400)
                    if "<svg" not in head:
                        failures.append("%s: %s is not SVG: %r" % (title, svg, head[:80]))
                else:
                    failures.append("%s: no plot saved (GET .../plot.svg failed)" % title)

        for name in sorted({n for n, _ in RUNS}):
            script = os.path.join(EXAMPLES, name + ".py")
            done = subprocess.run([sys.executable, script, "--server", server.base],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  timeout=120, env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"))
            last = done.stdout.strip().splitlines()[-1:] or [""]
            print("script %s: exit %d (%s)" % (name, done.returncode, last[0]))
            if done.returncode != 0:
                failures.append("script %s exited %d:\n%s" % (name, done.returncode, done.stdout))
        code, log = server.stop()
        if code != 0:
            failures.append("server exited %d: %s" % (code, log[-2000:]))

    print()
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("all examples passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
