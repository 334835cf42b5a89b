#!/usr/bin/env bash
# HTTP benchmarks of formation-server, on loopback, in one run:
#   1. GET /healthz with wrk -t2 -c64, against Debian's nginx serving a file
#      of the same 15 bytes, started here with 2 worker processes (its access
#      log off, or on with NGINX_ACCESS_LOG=1);
#   2. POST /api/v1/stabilizers/verify for the Jacobi transform n = 6 with
#      its stabilizer, with wrk's latency distribution.
# Usage: bench/http_bench.sh [DURATION]   (default 10s; SERVER=path overrides
# the binary, default build/release/server/formation-server). Installs wrk
# and nginx-light with apt when they are missing. Figures: docs/performance.md.
set -euo pipefail

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
server=${SERVER:-$repo_root/build/release/server/formation-server}
duration=${1:-10s}

missing=()
command -v wrk >/dev/null || missing+=(wrk)
command -v nginx >/dev/null || [[ -x /usr/sbin/nginx ]] || missing+=(nginx-light)
if [[ ${#missing[@]} -gt 0 ]]; then
  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
fi
nginx_bin=$(command -v nginx || echo /usr/sbin/nginx)
[[ -x "$server" ]] || { echo "no $server: run scripts/build.sh build/release first" >&2; exit 1; }

work=$(mktemp -d)
chmod 755 "$work"  # nginx's workers run as nobody and must read the file
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# formation-server: its defaults (2 socket threads, 2 workers, the access
# log on; IO_THREADS=1 to compare one socket thread)
# --compute-queue 128: the 64 connections of wrk are all served, not turned
# away with 503 (the default queue of 16 is admission control, not throughput)
# shellcheck disable=SC2046  # the optional flag is two words or none
"$server" --port 0 --data-dir "$work/data" $([[ -n "${IO_THREADS:-}" ]] && echo --io-threads "$IO_THREADS") \
  --threads 2 --compute-queue 128 \
  >"$work/server.out" 2>"$work/server.log" &
pids+=($!)
for _ in $(seq 100); do grep -q listening "$work/server.out" 2>/dev/null && break; sleep 0.05; done
port=$(sed -n 's/^listening on http:\/\/127.0.0.1:\([0-9]*\)$/\1/p' "$work/server.out")
[[ -n "$port" ]] || { echo "the server did not start"; cat "$work/server.log"; exit 1; }

# nginx serving the same body as a static file; NGINX_ACCESS_LOG=1 logs
# every request as formation-server does (buffered, as its access log is)
mkdir -p "$work/www" "$work/nginx"
if [[ -n "${NGINX_ACCESS_LOG:-}" ]]; then
  nginx_access_log="access_log $work/nginx/access.log combined buffer=64k flush=1s;"
else
  nginx_access_log="access_log off;"
fi
printf '{"status":"ok"}' >"$work/www/healthz"
nginx_port=$(free_port)
cat >"$work/nginx.conf" <<CONF
worker_processes 2;
daemon off;
pid $work/nginx/nginx.pid;
error_log $work/nginx/error.log;
events { worker_connections 1024; }
http {
  $nginx_access_log
  client_body_temp_path $work/nginx;
  server {
    listen 127.0.0.1:$nginx_port;
    root $work/www;
    location = /healthz { default_type application/json; }
  }
}
CONF
"$nginx_bin" -c "$work/nginx.conf" -p "$work/nginx" &
pids+=($!)
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$nginx_port/healthz" >/dev/null && break; sleep 0.05; done
curl -sf "http://127.0.0.1:$nginx_port/healthz" >/dev/null || { echo "nginx did not start"; cat "$work/nginx/error.log"; exit 1; }

rps() { sed -n 's/^Requests\/sec: *\([0-9.]*\).*/\1/p'; }

echo "== GET /healthz, formation-server (wrk -t2 -c64 -d$duration)"
wrk -t2 -c64 -d"$duration" "http://127.0.0.1:$port/healthz" | tee "$work/ours.txt"
echo "== GET /healthz, nginx static file"
wrk -t2 -c64 -d"$duration" "http://127.0.0.1:$nginx_port/healthz" | tee "$work/nginx.txt"

# POST /api/v1/stabilizers/verify for Jacobi n = 6 and its stabilizer
# (with its pairing: the default stabilizer is the matched one)
stabilizer=$(curl -s "http://127.0.0.1:$port/api/v1/stabilizers" -H 'Content-Type: application/json' \
      -d '{"transform":{"kind":"jacobi","n":6}}')
body=$(python3 -c 'import json,sys; s=json.loads(sys.argv[1]);
print(json.dumps({"transform": {"kind": "jacobi", "n": 6}, "d": s["d"], "pairing": s["pairing"]},
                 separators=(",", ":")))' "$stabilizer")
curl -s "http://127.0.0.1:$port/api/v1/stabilizers/verify" -H 'Content-Type: application/json' \
  -d "$body" | python3 -c 'import json,sys; sys.exit(0 if json.load(sys.stdin)["stable"] else 1)' ||
  { echo "the verified stabilizer is not stable"; exit 1; }
cat >"$work/verify.lua" <<LUA
wrk.method = "POST"
wrk.body = '$body'
wrk.headers["Content-Type"] = "application/json"
LUA
echo "== POST /api/v1/stabilizers/verify, n = 6"
wrk -t2 -c64 -d"$duration" --latency -s "$work/verify.lua" \
  "http://127.0.0.1:$port/api/v1/stabilizers/verify" | tee "$work/verify.txt"

ours=$(rps <"$work/ours.txt")
theirs=$(rps <"$work/nginx.txt")
verify=$(rps <"$work/verify.txt")
echo
echo "summary:"
python3 - "$ours" "$theirs" "$verify" <<'PY'
import sys
ours, theirs, verify = map(float, sys.argv[1:])
print(f"  /healthz: formation-server {ours:,.0f} req/s, nginx {theirs:,.0f} req/s, ratio {ours / theirs:.2f} (target >= 1.0)")
print(f"  /api/v1/stabilizers/verify n = 6: {verify:,.0f} req/s (target >= 10,000)")
PY
grep -c ' 200 ' "$work/server.log" | sed 's/^/  access-log lines with status 200: /'
if grep -q 'Non-2xx' "$work/verify.txt"; then
  echo "  verify answered with errors: $(grep 'Non-2xx' "$work/verify.txt")"
  exit 1
fi
