#!/usr/bin/python3
"""Two figures of the reference deployment (deploy/deployment.py), on this
machine:

1. Sweep throughput: runs per second of one sweep computed by one replica of
   one sweep worker, then by two replicas of one worker each, sharing a
   PostgreSQL database. The bar: two replicas at least 1.7 times one. Each
   sweep must record every run once, and the two aggregates must be equal.
   The runs: Jacobi n = 40 in the chain order started with the last agent,
   avoidance on, 50 simulated seconds from random initial positions, a
   stored stabilizer (about 27 ms of integration each here).
2. The REST write path: POST /api/v1/formations (a small document) over
   kept-alive connections, to one server on its SQLite file, then to one
   replica on PostgreSQL; both commit every write before they answer.

Usage: bench/sweep_bench.py [--server PATH] [--runs N] [--writes N]
[--connections C] (defaults: build/release/server/formation-server, 120
runs, 2000 writes over 4 connections). Exit status 1 when the sweep ratio
misses the bar. Figures: docs/deployment.md, "Measured"."""
import argparse
import http.client
import json
import os
import shutil
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "deploy"))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
import deployment  # noqa: E402
from server_process import Server  # noqa: E402

BAR = 1.7
N = 40
ORDER = [N - 1] + list(range(N - 1))


def call(port, method, path, body=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    data = json.dumps(body).encode() if body is not None else None
    conn.request(method, path, body=data, headers={"Content-Type": "application/json"})
    response = conn.getresponse()
    payload = response.read()
    conn.close()
    return response.status, dict(response.getheaders()), json.loads(payload) if payload else None


def sweep_body(stabilizer_id, runs):
    return {"simulation": {
        "transform": {"kind": "jacobi", "n": N, "order": ORDER},
        "stabilizer_id": stabilizer_id,
        "formation": {"shape": {"kind": "regular_polygon", "n": N, "side": 1}},
        "avoidance": {"detection_radius": 0.8, "avoidance_radius": 0.3},
        "initial": {"random": {"radius": 12}}, "duration": 50, "sample_interval": 1},
        "count": runs, "seed": 5}


def timed_sweep(port, runs):
    """(runs per second, the finished sweep, its run indices)."""
    status, _, stabilizer = call(port, "POST", "/api/v1/stabilizers",
                                 {"transform": {"kind": "jacobi", "n": N, "order": ORDER}})
    assert status == 201, stabilizer
    begin = time.monotonic()
    status, headers, started = call(port, "POST", "/api/v1/sweeps",
                                    sweep_body(stabilizer["id"], runs))
    assert status == 202, started
    while True:
        status, _, sweep = call(port, "GET", headers["Location"])
        if sweep["status"] != "running":
            break
        time.sleep(0.02)
    seconds = time.monotonic() - begin
    _, _, page = call(port, "GET", headers["Location"] + "/runs?limit=500")
    return runs / seconds, sweep, [r["index"] for r in page["items"]]


def sweep_on(server, replicas, runs):
    state = tempfile.mkdtemp(prefix="formation-sweep-bench-")
    try:
        d = deployment.start(state, replicas=replicas, server=server,
                             extra_flags=("--sweep-workers", "1"))
        return timed_sweep(d["nginx"]["port"], runs)
    finally:
        deployment.stop(state)
        shutil.rmtree(state, ignore_errors=True)


def writes_per_second(port, writes, connections):
    per = writes // connections
    errors = []

    def client():
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        body = json.dumps({"shape": {"kind": "regular_polygon", "n": 6, "side": 1}}).encode()
        for _ in range(per):
            conn.request("POST", "/api/v1/formations", body=body,
                         headers={"Content-Type": "application/json"})
            response = conn.getresponse()
            response.read()
            if response.status != 201:
                errors.append(response.status)
        conn.close()

    threads = [threading.Thread(target=client) for _ in range(connections)]
    begin = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[:5]
    return per * connections / (time.monotonic() - begin)


def write_path(server, writes, connections):
    with Server(server) as sqlite_server:
        sqlite_rate = writes_per_second(sqlite_server.port, writes, connections)
    state = tempfile.mkdtemp(prefix="formation-write-bench-")
    try:
        d = deployment.start(state, replicas=1, server=server)
        postgres_rate = writes_per_second(d["replicas"][0]["port"], writes, connections)
    finally:
        deployment.stop(state)
        shutil.rmtree(state, ignore_errors=True)
    return sqlite_rate, postgres_rate


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", default=deployment.DEFAULT_SERVER)
    parser.add_argument("--runs", type=int, default=120)
    parser.add_argument("--writes", type=int, default=2000)
    parser.add_argument("--connections", type=int, default=4)
    args = parser.parse_args()

    one, one_sweep, one_indices = sweep_on(args.server, 1, args.runs)
    two, two_sweep, two_indices = sweep_on(args.server, 2, args.runs)
    once = one_indices == list(range(args.runs)) == two_indices
    same = one_sweep["aggregate"] == two_sweep["aggregate"]
    print("sweep of %d runs: 1 replica %.1f runs/s, 2 replicas %.1f runs/s: %.2fx (bar %.1fx); "
          "each run once: %s; aggregates equal: %s" % (args.runs, one, two, two / one, BAR,
                                                      once, same))
    sqlite_rate, postgres_rate = write_path(args.server, args.writes, args.connections)
    print("REST writes (POST /api/v1/formations, %d over %d connections): SQLite %.0f/s, "
          "PostgreSQL %.0f/s" % (args.writes, args.connections, sqlite_rate, postgres_rate))
    return 0 if two / one >= BAR and once and same else 1


if __name__ == "__main__":
    sys.exit(main())
