#!/usr/bin/python3
"""Installs the tests' npm packages into a directory of the build tree.

package.json and package-lock.json beside this script are the one manifest of
every npm package a test uses (docs/testing.md). They are copied into DIR and
`npm ci` installs exactly what the lock says into DIR/node_modules, which the
tests that run Node are given (FORMATION_NODE_MODULES, tests/CMakeLists.txt).
ctest runs this as the test npm.install, the setup of the fixture npm_tools.

A node_modules installed from the same manifest and lock is kept: the copy of
the lock written there after a successful install is compared, so a rerun
costs a file comparison instead of an install. npm ci removes node_modules
before it installs, so a failed or interrupted install leaves no copy behind
and the next run installs again.

Install scripts are not run (--ignore-scripts): none of the packages needs
one, and the one the lock has (@scarf/scarf's, install analytics) would only
try to reach the internet.

Run: npm_ci.py DIR   (DIR is created when missing)"""
import fcntl
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
FILES = ("package.json", "package-lock.json")
INSTALLED = ".formation-installed-lock.json"  # inside node_modules: gone with it
NODE_AT_LEAST = (20, 19)  # the engines of @redocly/cli and package.json


def read(path):
    try:
        with open(path, "rb") as f:
            return f.read()
    except FileNotFoundError:
        return None


def node_version():
    done = subprocess.run(["node", "--version"], capture_output=True, text=True, check=True)
    return tuple(int(x) for x in done.stdout.strip().lstrip("v").split(".")[:2])


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    target = os.path.abspath(sys.argv[1])
    for tool in ("node", "npm"):
        if shutil.which(tool) is None:
            print("%s is missing: scripts/install-deps.sh installs it" % tool, file=sys.stderr)
            return 1
    if node_version() < NODE_AT_LEAST:
        print("node %s is older than %d.%d, which the packages need"
              % (".".join(map(str, node_version())), *NODE_AT_LEAST), file=sys.stderr)
        return 1
    os.makedirs(target, exist_ok=True)
    wanted = {name: read(os.path.join(HERE, name)) for name in FILES}
    modules = os.path.join(target, "node_modules")
    # Two ctest runs in the same tree take turns.
    with open(os.path.join(target, ".npm_ci.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        current = all(read(os.path.join(target, n)) == wanted[n] for n in FILES)
        if current and read(os.path.join(modules, INSTALLED)) == wanted["package-lock.json"]:
            print("%s matches package-lock.json: nothing to install" % modules)
            return 0
        for name in FILES:
            with open(os.path.join(target, name), "wb") as f:
                f.write(wanted[name])
        begin = time.monotonic()
        command = ["npm", "ci", "--no-audit", "--no-fund", "--ignore-scripts"]
        print("in %s: %s" % (target, " ".join(command)), flush=True)
        env = dict(os.environ, npm_config_update_notifier="false")
        done = subprocess.run(command, cwd=target, env=env, timeout=840)
        if done.returncode != 0:
            print("npm ci failed (exit %d)" % done.returncode, file=sys.stderr)
            return 1
        with open(os.path.join(modules, INSTALLED), "wb") as f:
            f.write(wanted["package-lock.json"])
        print("installed in %.1f s" % (time.monotonic() - begin))
    return 0


if __name__ == "__main__":
    sys.exit(main())
