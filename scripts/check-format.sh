#!/usr/bin/env bash
# The C++ sources as Debian's clang-format 14 formats them (.clang-format):
# lists every file that differs and exits non-zero. With --fix, formats them
# in place instead. docs/testing.md, "Formatting".
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"
formatter=${CLANG_FORMAT:-clang-format-14}
mapfile -t files < <(git ls-files '*.cpp' '*.hpp')
if [[ "${1:-}" == "--fix" ]]; then
  "$formatter" -i "${files[@]}"
  exit 0
fi
unformatted=()
for f in "${files[@]}"; do
  if ! "$formatter" --dry-run --Werror "$f" >/dev/null 2>&1; then unformatted+=("$f"); fi
done
if [[ ${#unformatted[@]} -eq 0 ]]; then
  echo "check-format: ${#files[@]} files formatted as $formatter formats them"
  exit 0
fi
echo "check-format: ${#unformatted[@]} of ${#files[@]} files differ from $formatter's format:" >&2
printf '  %s\n' "${unformatted[@]}" >&2
echo "run scripts/check-format.sh --fix (or $formatter -i FILE) and commit the result" >&2
exit 1
