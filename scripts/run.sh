#!/usr/bin/env bash
# Install what is missing, build build/release, run formation-server with its
# embedded defaults: 127.0.0.1:8080, the SQLite database under ./data.
# Arguments are passed through (formation-server --help lists them).
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"

./scripts/install-deps.sh
./scripts/build.sh build/release
exec ./build/release/server/formation-server "$@"
