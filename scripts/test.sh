#!/usr/bin/env bash
# Install what is missing, then:
#   0. check the C++ sources' format (clang-format 14, scripts/check-format.sh),
#   1. build build/release (GCC, Release, warnings as errors) and run all tests,
#   2. run every benchmark binary once, briefly, as a smoke test,
#   3. build build/sanitize-clang (clang 14, ASan + UBSan, RelWithDebInfo, with
#      the libFuzzer targets) and run the tests not labelled release_only,
#   4. run clang-tidy over core/, api/, server/ and clients/cli/ with that
#      tree's compile commands (scripts/check-tidy.sh, at most 8 minutes),
#   5. build build/tsan-clang (clang 14, ThreadSanitizer: the API tests and
#      the server, linked with the release tree's core) and run the tests
#      labelled tsan,
#   6. run the two fuzz targets side by side for $FUZZ_SECONDS (default 60) each.
# Prints each step's duration, and a table of them at the end. Exits non-zero
# on the first failure. Parallelism: $JOBS (default 2). docs/testing.md.
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"
jobs=${JOBS:-2}
fuzz_seconds=${FUZZ_SECONDS:-60}
sanitize_dir=build/sanitize-clang
tsan_dir=build/tsan-clang
# Symbolised ASan and UBSan reports (llvm-14, scripts/install-deps.sh).
export ASAN_SYMBOLIZER_PATH=${ASAN_SYMBOLIZER_PATH:-/usr/lib/llvm-14/bin/llvm-symbolizer}

step_names=()
step_seconds=()
current_step=""
step_started=$SECONDS

duration() { printf '%dm%02ds' $(($1 / 60)) $(($1 % 60)); }

summary() {
  echo
  echo "test.sh: step durations"
  local i
  for i in "${!step_names[@]}"; do
    printf '  %-28s %8s\n' "${step_names[$i]}" "$(duration "${step_seconds[$i]}")"
  done
  if [[ -n "$current_step" ]]; then
    printf '  %-28s %8s (failed)\n' "$current_step" "$(duration $((SECONDS - step_started)))"
  fi
  printf '  %-28s %8s\n' "total" "$(duration "$SECONDS")"
}

all_steps_done=false
on_exit() {
  local rc=$?
  # a run stopped from outside (a signal) may reach here with status 0
  if [[ $rc -eq 0 && $all_steps_done != true ]]; then rc=1; fi
  summary
  if [[ $rc -eq 0 ]]; then
    echo
    echo "test.sh: ALL PASSED (format, release tests, benchmark smoke run, sanitizer tests, clang-tidy, thread sanitizer tests, fuzzing)"
  else
    echo
    echo "test.sh: FAILED (exit code $rc) during: ${current_step:-setup}" >&2
  fi
  exit "$rc"
}
trap on_exit EXIT
trap 'exit 143' TERM
trap 'exit 130' INT

# run_step NAME COMMAND...: runs the command as one timed step.
run_step() {
  current_step=$1
  shift
  step_started=$SECONDS
  printf '\n==> %s\n' "$current_step"
  "$@"
  local took=$((SECONDS - step_started))
  step_names+=("$current_step")
  step_seconds+=("$took")
  printf '==> %s: %s\n' "$current_step" "$(duration "$took")"
  current_step=""
}

benchmark_smoke_run() {
  local bench_dir=build/release/bench benches=() f b
  shopt -s nullglob
  for f in "$bench_dir"/*; do
    if [[ -f "$f" && -x "$f" ]]; then benches+=("$f"); fi
  done
  shopt -u nullglob
  if [[ ${#benches[@]} -eq 0 ]]; then
    echo "no benchmark binaries found in $bench_dir" >&2
    return 1
  fi
  for b in "${benches[@]}"; do
    echo "--- $b"
    "$b" --benchmark_min_time=0.01
  done
}

# A clang 14 tree of tests without benchmarks: clang_tree DIR OPTIMISATION
# [cmake args...]. -gline-tables-only is enough for symbolised stacks and
# keeps the debug information (Beast, Eigen) from dominating compile and link
# time. Warnings are not errors here: the release tree (GCC) keeps -Werror.
clang_tree() {
  local dir=$1 optimisation=$2
  shift 2
  ./scripts/build.sh "$dir" \
    -DCMAKE_CXX_COMPILER=clang++-14 \
    -DFORMATION_WARNINGS_AS_ERRORS=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$optimisation -gline-tables-only -DNDEBUG" \
    -DFORMATION_BUILD_TESTS=ON \
    -DFORMATION_BUILD_BENCHMARKS=OFF \
    "$@"
}

# clang's ASan + UBSan instead of GCC's: one tree that also builds the fuzzers.
sanitizer_build() {
  clang_tree "$sanitize_dir" -O2 -DFORMATION_SANITIZE=ON -DFORMATION_FUZZ=ON
}

sanitizer_tests() {
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir "$sanitize_dir" --output-on-failure -j "$jobs" -LE release_only
}

# The API tests and the server under ThreadSanitizer. core/ is the release
# tree's library, not rebuilt: it is single-threaded and shares no state, and
# building it again would take as long as all the rest of this tree.
tsan_build() {
  TARGETS="formation_api_tests formation-server tsan_data_race" clang_tree "$tsan_dir" -O1 \
    -DFORMATION_TSAN=ON "-DFORMATION_CORE_LIBRARY=$repo_root/build/release/core/libformation_core.a"
}

# setarch -R: without address-space randomisation, so that ThreadSanitizer's
# fixed memory layout fits whatever mmap randomisation the kernel is set to.
tsan_tests() {
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    setarch "$(uname -m)" -R \
    ctest --test-dir "$tsan_dir" --output-on-failure -j "$jobs" -L tsan
}

# Both fuzz targets at once (one core each), from a copy of the seed corpus
# and the regression inputs, so that the source tree is not written to.
# A crash, a timeout, a leak or a finding (tests/fuzz/fuzz_check.hpp) fails
# the step; its input is printed and kept under $sanitize_dir/fuzz-run.
fuzzing() {
  local out="$repo_root/$sanitize_dir/fuzz-run" target pids=() failed=()
  rm -rf "$out"
  for target in fuzz_http fuzz_json; do
    mkdir -p "$out/$target/corpus" "$out/$target/artifacts"
    (
      cd "$out/$target"
      ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        "$repo_root/$sanitize_dir/tests/fuzz/$target" \
        -seed=1 -timeout=10 -rss_limit_mb=2048 -max_len=4096 \
        -max_total_time="$fuzz_seconds" -print_final_stats=1 \
        -artifact_prefix="$out/$target/artifacts/" \
        corpus "$repo_root/tests/fuzz/corpus/$target" \
        "$repo_root/tests/fuzz/regressions/$target" >log 2>&1
    ) &
    pids+=($!)
  done
  local i=0
  for target in fuzz_http fuzz_json; do
    if ! wait "${pids[$i]}"; then failed+=("$target"); fi
    i=$((i + 1))
  done
  for target in fuzz_http fuzz_json; do
    echo "--- $target: $(grep -E '^(#[0-9]+ +DONE|stat::number_of_executed_units)' \
      "$out/$target/log" | tail -1)"
  done
  if [[ ${#failed[@]} -eq 0 ]]; then return 0; fi
  for target in "${failed[@]}"; do
    echo "--- $target FAILED; the end of its log:" >&2
    tail -60 "$out/$target/log" >&2
    local artifact
    for artifact in "$out/$target"/artifacts/*; do
      [[ -f "$artifact" ]] || continue
      echo "--- input $artifact (as a Python bytes literal):" >&2
      python3 -c 'import sys; print(repr(open(sys.argv[1], "rb").read()))' "$artifact" >&2
    done
  done
  echo "keep a fixed crash as tests/fuzz/regressions/<target>/<name> (docs/testing.md)" >&2
  return 1
}

run_step "install dependencies" ./scripts/install-deps.sh
run_step "format check" ./scripts/check-format.sh
run_step "release build" ./scripts/build.sh build/release \
  -DFORMATION_BUILD_TESTS=ON -DFORMATION_BUILD_BENCHMARKS=ON
run_step "release tests" ctest --test-dir build/release --output-on-failure -j "$jobs"
run_step "benchmark smoke run" benchmark_smoke_run
run_step "sanitizer build" sanitizer_build
run_step "sanitizer tests" sanitizer_tests
run_step "clang-tidy" ./scripts/check-tidy.sh "$sanitize_dir"
run_step "thread sanitizer build" tsan_build
run_step "thread sanitizer tests" tsan_tests
run_step "fuzzing" fuzzing
all_steps_done=true
