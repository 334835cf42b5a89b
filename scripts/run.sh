#!/usr/bin/env bash
# Install what is missing, build build/release, run the main program with its
# embedded defaults. Arguments are passed through to the program.
# Until the server exists the main program is the command-line client
# formation-cli (no arguments: stabilize the Jacobi transform for n = 6).
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"

./scripts/install-deps.sh
./scripts/build.sh build/release
exec ./build/release/clients/cli/formation-cli "$@"
