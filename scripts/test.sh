#!/usr/bin/env bash
# Install what is missing, then:
#   1. build build/release (Release, warnings as errors) and run all tests,
#   2. run every benchmark binary once, briefly, as a smoke test,
#   3. build build/sanitize (ASan + UBSan, RelWithDebInfo) and run all tests.
# Exits non-zero on the first failure. Parallelism: $JOBS (default 2).
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"
jobs=${JOBS:-2}

step() { printf '\n==> %s\n' "$*"; }
on_exit() {
  local rc=$?
  if [[ $rc -eq 0 ]]; then
    echo
    echo "test.sh: ALL PASSED (release tests, benchmark smoke run, sanitizer tests)"
  else
    echo
    echo "test.sh: FAILED (exit code $rc) during: ${current_step:-setup}" >&2
  fi
}
current_step=""
trap on_exit EXIT

current_step="install dependencies"; step "$current_step"
./scripts/install-deps.sh

current_step="release build"; step "$current_step"
./scripts/build.sh build/release -DFORMATION_BUILD_TESTS=ON -DFORMATION_BUILD_BENCHMARKS=ON

current_step="release tests"; step "$current_step"
ctest --test-dir build/release --output-on-failure -j "$jobs"

current_step="benchmark smoke run"; step "$current_step"
bench_dir=build/release/bench
shopt -s nullglob
benches=()
for f in "$bench_dir"/*; do
  if [[ -f "$f" && -x "$f" ]]; then benches+=("$f"); fi
done
if [[ ${#benches[@]} -eq 0 ]]; then
  echo "no benchmark binaries found in $bench_dir" >&2
  exit 1
fi
for b in "${benches[@]}"; do
  echo "--- $b"
  "$b" --benchmark_min_time=0.01
done

current_step="sanitizer build"; step "$current_step"
# Warnings stay on here but are not errors: with ASan instrumentation GCC 12
# reports false -Wmaybe-uninitialized inside std::variant/std::vector (seen);
# the release tree above keeps -Werror.
./scripts/build.sh build/sanitize \
  -DFORMATION_SANITIZE=ON \
  -DFORMATION_WARNINGS_AS_ERRORS=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFORMATION_BUILD_TESTS=ON \
  -DFORMATION_BUILD_BENCHMARKS=OFF

current_step="sanitizer tests"; step "$current_step"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/sanitize --output-on-failure -j "$jobs"

current_step=""
