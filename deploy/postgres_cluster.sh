#!/usr/bin/env bash
# A throw-away PostgreSQL cluster on a loopback port, for the tests and the
# reference deployment (deploy/deployment.py):
#   deploy/postgres_cluster.sh start DIR   initdb, start the server, write its
#                                          URL to DIR/url
#   deploy/postgres_cluster.sh stop DIR    stop it and remove its files
# Debian's PostgreSQL 15 (/usr/lib/postgresql/15/bin, or $PG_BIN). initdb
# refuses to run as root: as root the cluster belongs to the postgres user.
# The cluster itself lives in a new directory under ${TMPDIR:-/tmp}, which
# the postgres user can reach wherever DIR is (DIR/cluster names it). The
# server listens on 127.0.0.1 only, with its Unix socket in that directory
# (-k), so that it meets no other cluster on the machine. Clients connect as
# the superuser "postgres" with trust authentication: loopback only, for
# tests and trials, not for a database that holds anything of value.
set -euo pipefail

action=${1:?usage: postgres_cluster.sh start|stop DIR}
dir=${2:?usage: postgres_cluster.sh start|stop DIR}
pg_bin=${PG_BIN:-/usr/lib/postgresql/15/bin}

as_owner() {
  if [[ $(id -u) -eq 0 ]]; then
    runuser -u postgres -- "$@"
  else
    "$@"
  fi
}

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}

stop() {
  local cluster
  cluster=$(cat "$dir/cluster" 2>/dev/null || true)
  if [[ -n "$cluster" && -f "$cluster/data/postmaster.pid" ]]; then
    as_owner "$pg_bin/pg_ctl" -D "$cluster/data" stop -m fast -w >/dev/null || true
  fi
  if [[ -n "$cluster" ]]; then rm -rf "$cluster"; fi
  rm -f "$dir/cluster" "$dir/url"
}

start() {
  stop  # what an earlier run left
  mkdir -p "$dir"
  local cluster
  cluster=$(mktemp -d "${TMPDIR:-/tmp}/formation-postgres.XXXXXX")
  echo "$cluster" >"$dir/cluster"
  mkdir -p "$cluster/socket"
  if [[ $(id -u) -eq 0 ]]; then
    chown -R postgres: "$cluster"
  fi
  as_owner "$pg_bin/initdb" -D "$cluster/data" -U postgres -A trust --no-sync \
    >"$cluster/initdb.log" 2>&1 || { cat "$cluster/initdb.log" >&2; exit 1; }
  local port attempt
  for attempt in 1 2 3; do
    port=$(free_port)
    if as_owner "$pg_bin/pg_ctl" -D "$cluster/data" -l "$cluster/server.log" -w -t 30 start \
      -o "-c listen_addresses=127.0.0.1 -p $port -k $cluster/socket -c max_connections=200" \
      >/dev/null; then
      echo "postgresql://postgres@127.0.0.1:$port/postgres" >"$dir/url"
      echo "PostgreSQL on 127.0.0.1:$port ($cluster)"
      return 0
    fi
    echo "postgres_cluster.sh: the server did not start on port $port (attempt $attempt)" >&2
    tail -5 "$cluster/server.log" >&2 || true
  done
  exit 1
}

case "$action" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: postgres_cluster.sh start|stop DIR" >&2; exit 2 ;;
esac
