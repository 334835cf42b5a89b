#!/usr/bin/python3
"""The tests' npm packages as npm_ci.py installed them, and Node scripts run
beside them. Standard library only.

FORMATION_NODE_MODULES names the node_modules directory (ctest sets it for
the tests that need it: the npm_tools fixture's
<build>/tests/npm/node_modules). ESM imports resolve from the importing
file's own directory, walking up, and not from NODE_PATH: so a script runs
from a copy in a fresh directory inside the install directory, where Node
finds that node_modules one level up. The copy is made at every run, so
the source tree's script is the one that runs, and removed afterwards.

Run: npm_tools.py SCRIPT.mjs [ARGS...]   runs SCRIPT that way with node,
with its exit code."""
import os
import shutil
import subprocess
import sys
import tempfile

ENV = "FORMATION_NODE_MODULES"


def node_modules():
    """The node_modules directory the tests' packages are in."""
    path = os.environ.get(ENV)
    if not path:
        raise RuntimeError(
            "%s is not set: run the test through ctest (its fixture npm.install installs the "
            "packages), or run tests/integration/npm_ci.py DIR and set %s=DIR/node_modules"
            % (ENV, ENV))
    if not os.path.isdir(path):
        raise RuntimeError("%s=%s is not a directory: tests/integration/npm_ci.py installs it"
                           % (ENV, path))
    if shutil.which("node") is None:
        raise RuntimeError("node is missing: scripts/install-deps.sh installs it")
    return os.path.abspath(path)


class NodeScript:
    """A copy of a Node script in a new directory beside node_modules.

    command(*args) is the command line that runs it; close() (or leaving a
    with block) removes the copy."""

    def __init__(self, script):
        self.dir = tempfile.mkdtemp(prefix="run-", dir=os.path.dirname(node_modules()))
        self.path = os.path.join(self.dir, os.path.basename(script))
        shutil.copy(script, self.path)

    def command(self, *args):
        return ["node", self.path, *args]

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        script = NodeScript(sys.argv[1])
    except RuntimeError as e:
        print(e, file=sys.stderr)
        return 1
    with script:
        return subprocess.run(script.command(*sys.argv[2:])).returncode


if __name__ == "__main__":
    sys.exit(main())
