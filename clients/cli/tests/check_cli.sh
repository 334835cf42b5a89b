#!/bin/sh
# check_cli.sh EXPECTED_EXIT_CODE [EXTENDED_REGEX...] -- PROGRAM [ARGS...]
# Runs PROGRAM, shows its stdout and stderr, and succeeds only when it exits
# with EXPECTED_EXIT_CODE and its combined output matches every regex.
# (ctest's PASS_REGULAR_EXPRESSION would ignore the exit code, hence this.)
set -u
expected=$1
shift
n=0
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  n=$((n + 1))
  eval "regex_$n=\$1"
  shift
done
if [ $# -lt 2 ]; then
  echo "usage: check_cli.sh CODE [REGEX...] -- PROGRAM [ARGS...]" >&2
  exit 2
fi
shift  # the --

output=$("$@" 2>&1)
code=$?
printf '%s\n' "$output"
status=0
if [ "$code" -ne "$expected" ]; then
  echo "check_cli: exit code $code, expected $expected" >&2
  status=1
fi
regex=""
i=1
while [ "$i" -le "$n" ]; do
  eval "regex=\$regex_$i"
  if ! printf '%s\n' "$output" | grep -E -q -- "$regex"; then
    echo "check_cli: output does not match: $regex" >&2
    status=1
  fi
  i=$((i + 1))
done
exit $status
