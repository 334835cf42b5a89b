#!/usr/bin/env bash
# Configure and build: scripts/build.sh [build-dir] [extra cmake args...]
# Ninja, Release, warnings as errors (later -D arguments override these).
# Parallelism: $JOBS (default 2). $TARGETS (space-separated) builds only
# those targets and what they need; default: everything.
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${1:-build/release}
if [[ $# -gt 0 ]]; then shift; fi
case "$build_dir" in
  /*) ;;
  *) build_dir="$repo_root/$build_dir" ;;
esac
jobs=${JOBS:-2}

cmake -S "$repo_root" -B "$build_dir" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release \
  -DFORMATION_WARNINGS_AS_ERRORS=ON \
  "$@"
targets=()
for target in ${TARGETS:-}; do targets+=(--target "$target"); done
cmake --build "$build_dir" -j "$jobs" "${targets[@]}"
