#!/usr/bin/env bash
# Install what is missing, build the server alone in build/release (not the
# tests or benchmarks: scripts/test.sh builds those), run formation-server
# with its embedded defaults: 127.0.0.1:8080, the SQLite database under ./data.
# Arguments are passed through (formation-server --help lists them).
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"

./scripts/install-deps.sh --server
TARGETS=formation-server ./scripts/build.sh build/release \
  -DFORMATION_BUILD_TESTS=OFF -DFORMATION_BUILD_BENCHMARKS=OFF
exec ./build/release/server/formation-server "$@"
