#!/usr/bin/python3
"""api/openapi.json linted by Redocly CLI with its recommended rules: fails on
any problem, warnings included.

redocly lint exits non-zero on errors only, so its JSON report is read and
every error and warning counts. The problems are printed one a line (rule,
JSON pointer, line, message). Redocly runs from the install directory, so
that no redocly.yaml of the caller's directory changes the rules, with its
telemetry and update notice off.

Run: openapi_lint.py OPENAPI.json, with FORMATION_NODE_MODULES naming the
node_modules that hold @redocly/cli (tests/integration/npm_tools.py)."""
import json
import os
import subprocess
import sys

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
from npm_tools import node_modules  # noqa: E402


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    document = os.path.abspath(sys.argv[1])
    try:
        modules = node_modules()
    except RuntimeError as e:
        print(e, file=sys.stderr)
        return 1
    redocly = os.path.join(modules, ".bin", "redocly")
    env = dict(os.environ, REDOCLY_TELEMETRY="off", REDOCLY_SUPPRESS_UPDATE_NOTICE="true")
    done = subprocess.run([redocly, "lint", "--extends", "recommended", "--format", "json",
                           "--max-problems", "100000", document],
                          cwd=os.path.dirname(modules), env=env, capture_output=True, text=True,
                          timeout=120)
    try:
        report = json.loads(done.stdout)
    except ValueError:
        print("redocly lint exited %d without a JSON report:\n%s%s"
              % (done.returncode, done.stdout, done.stderr), file=sys.stderr)
        return 1
    for p in report.get("problems", []):
        where = p.get("location") or [{}]
        start = where[0].get("start", {})
        print("%s %s at %s (line %s): %s" % (p.get("severity"), p.get("ruleId"),
                                            where[0].get("pointer", "?"), start.get("line", "?"),
                                            p.get("message")))
    totals = report.get("totals", {})
    errors, warnings = totals.get("errors", 0), totals.get("warnings", 0)
    print("%s: %d errors, %d warnings (redocly %s, exit %d)"
          % (sys.argv[1], errors, warnings, report.get("version", "?"), done.returncode))
    return 1 if errors or warnings or done.returncode != 0 else 0


if __name__ == "__main__":
    sys.exit(main())
