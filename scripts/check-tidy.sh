#!/usr/bin/env bash
# Run clang-tidy 14 (the checks of .clang-tidy) over the project's own
# translation units in core/, api/, server/ and clients/cli/, and fail on any
# finding: scripts/check-tidy.sh [build-dir]
#
# The build directory must be a configured clang 14 tree (default
# build/sanitize-clang, the sanitizer tree of scripts/test.sh): clang-tidy
# takes its compile commands, whose flags clang understands as GCC's may not.
# The run is capped at $TIDY_MINUTES (default 8) minutes; past the cap the
# step fails and says so. Parallelism: $JOBS (default 2).
# docs/testing.md, "Static analysis".
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${1:-build/sanitize-clang}
case "$build_dir" in
  /*) ;;
  *) build_dir="$repo_root/$build_dir" ;;
esac
jobs=${JOBS:-2}
minutes=${TIDY_MINUTES:-8}

if [[ ! -f "$build_dir/compile_commands.json" ]]; then
  echo "check-tidy: no $build_dir/compile_commands.json (configure the clang tree first)" >&2
  exit 2
fi

# The compilation database clang-tidy reads, all of whose files it checks:
# the tree's entries for the sources under the four directories, without the precompiled-header flags
# (the generated api_documents.cpp lives in the build tree and is left out).
# clang-tidy's checks visit every declaration of a translation unit: through
# the precompiled header that is all of Beast, Eigen and nlohmann-json in
# every file, about three times the work of the headers the file includes.
tidy_dir="$build_dir/clang-tidy"
mkdir -p "$tidy_dir"
mapfile -t sources < <(
  /usr/bin/python3 - "$build_dir/compile_commands.json" "$repo_root" "$tidy_dir" <<'PY'
import json, os, re, sys
database, root, out = sys.argv[1:4]
dirs = [os.path.join(root, d) + os.sep for d in ("core", "api", "server", "clients/cli")]
kept = []
for entry in json.load(open(database)):
    path = entry["file"]
    if not os.path.isabs(path):
        path = os.path.join(entry["directory"], path)
    if not any(path.startswith(d) for d in dirs) or "/tests/" in path[len(root):]:
        continue
    command = re.sub(r" -Xclang -include(-pch)? -Xclang \S+", "", entry["command"])
    kept.append(dict(entry, file=path, command=command))
with open(os.path.join(out, "compile_commands.json"), "w") as f:
    json.dump(kept, f, indent=1)
for entry in sorted(kept, key=lambda e: e["file"]):
    print(entry["file"])
PY
)
if [[ ${#sources[@]} -eq 0 ]]; then
  echo "check-tidy: no sources of core/, api/, server/ or clients/cli/ in the database" >&2
  exit 2
fi
echo "check-tidy: ${#sources[@]} translation units, $jobs at a time, at most $minutes min"

status=0
timeout --signal=TERM "${minutes}m" \
  run-clang-tidy-14 -clang-tidy-binary clang-tidy-14 -p "$tidy_dir" -j "$jobs" -quiet \
  >"$tidy_dir/clang-tidy.log" 2>&1 || status=$?
# run-clang-tidy prints each command and clang-tidy's statistics: show the findings.
grep -vE '^(clang-tidy-14 |[0-9]+ warnings? (and [0-9]+ errors? )?generated\.|Suppressed [0-9]+ warnings|Use -header-filter|Error while processing)' \
  "$tidy_dir/clang-tidy.log" | grep -v '^$' || true
if [[ $status -eq 124 ]]; then
  echo "check-tidy: FAILED: not done within $minutes minutes (TIDY_MINUTES)" >&2
elif [[ $status -ne 0 ]]; then
  echo "check-tidy: FAILED: the findings above (the whole log: $tidy_dir/clang-tidy.log)" >&2
else
  echo "check-tidy: no findings"
fi
exit "$status"
