#!/usr/bin/env bash
# WebSocket stream benchmarks of formation-server, on loopback,
# each scenario against a fresh server (so CPU and peak RSS are its own):
#   1. throughput: one client, n = 100, fps and speed "max", sample interval
#      0.001 s, stopped after $SECONDS_THROUGHPUT s (bar >= 2000 frames/s);
#   2. fan-out: $CLIENTS clients on one client thread, n = 6, fps 30, speed 1,
#      10 simulated seconds (bar >= 99 % of the frames on time).
# Usage: bench/stream_bench.sh [throughput|fanout]   (default both)
# SERVER=path and LOAD=path override the binaries (defaults in build/release);
# SERVER_ARGS adds server flags (e.g. "--io-threads 2"). Exits non-zero when
# a run failed (an error is reported in its block, not hidden).
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
server=${SERVER:-$repo_root/build/release/server/formation-server}
load=${LOAD:-$repo_root/build/release/tools/stream_load}
clients=${CLIENTS:-200}
seconds_throughput=${SECONDS_THROUGHPUT:-5}
scenarios=("$@")
[[ ${#scenarios[@]} -gt 0 ]] || scenarios=(throughput fanout)
for b in "$server" "$load"; do
  [[ -x "$b" ]] || { echo "no $b: run scripts/build.sh build/release first" >&2; exit 1; }
done

work=$(mktemp -d)
server_pid=""
cleanup() {
  if [[ -n "$server_pid" ]]; then kill "$server_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

start_server() {
  rm -rf "$work/data"
  # shellcheck disable=SC2086  # SERVER_ARGS is a list of flags
  "$server" --port 0 --data-dir "$work/data" ${SERVER_ARGS:-} "$@" >"$work/server.out" 2>"$work/server.log" &
  server_pid=$!
  for _ in $(seq 100); do grep -q listening "$work/server.out" 2>/dev/null && break; sleep 0.05; done
  port=$(sed -n '1s/^listening on http:\/\/127.0.0.1:\([0-9]*\)$/\1/p' "$work/server.out")
  [[ -n "$port" ]] || { echo "the server did not start"; cat "$work/server.log"; exit 1; }
}

stop_server() {
  local how="SIGTERM" rc=0
  kill -TERM "$server_pid" 2>/dev/null || how="had already exited"
  wait "$server_pid" || rc=$?
  server_pid=""
  echo "  server: $how, exit code $rc"
  if [[ $rc -ne 0 ]]; then
    status=1
    tail -n 20 "$work/server.log"
  fi
}

status=0
for scenario in "${scenarios[@]}"; do
  case $scenario in
    # one run of n = 100 and 100,001 samples (t = 0 to 100 s): 10,000,100
    # samples x agents, over the default --max-sample-agents (docs/security.md)
    throughput) args=(--seconds "$seconds_throughput"); server_args=(--max-sample-agents 10000100) ;;
    # every client is 127.0.0.1: over the default --max-streams-per-client
    fanout) args=(--clients "$clients"); server_args=(--max-streams-per-client "$clients") ;;
    *) echo "unknown scenario $scenario (throughput or fanout)" >&2; exit 2 ;;
  esac
  start_server "${server_args[@]}"
  "$load" --port "$port" --server-pid "$server_pid" --scenario "$scenario" "${args[@]}" |
    tee -a "$work/results.txt" || status=1
  stop_server
  echo
done

echo "summary:"
python3 - "$work/results.txt" <<'PY'
import json, sys
for line in open(sys.argv[1]):
    if not line.startswith("RESULT "):
        continue
    r = json.loads(line[len("RESULT "):])
    cpu, rss = r["server_cpu_percent"], r["server_max_rss_mb"]
    server = f"server CPU {cpu:.0f} %, max RSS {rss:.1f} MB" if cpu is not None else "server figures n/a"
    errors = f"errors: {r['transport_errors']} connection, {r['server_errors']} server"
    if r["scenario"] == "throughput":
        bar = "met" if r["bar_met"] else "NOT met"
        print(f"  throughput: {r['frames_per_s']:,.0f} frames/s, {r['bytes_per_frame']:,.0f} B/frame, "
              f"{r['mb_per_s']:.1f} MB/s (bar >= 2000: {bar}); {errors}; {server}")
    elif "on_time_percent" in r:
        bar = "met" if r["bar_met"] else "NOT met"
        print(f"  fan-out, {r['clients']} clients: {r['frames']} frames, {r['on_time_percent']:.2f} % on time "
              f"(bar >= 99 %: {bar}), p99 {r['lateness_ms']['p99']:.1f} ms; {errors}; {server}")
    else:
        print(f"  fan-out, {r['clients']} clients: {r['frames']} frames; {errors}; {server}")
PY
exit $status
