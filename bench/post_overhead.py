#!/usr/bin/python3
"""The time a POST /api/v1/simulations spends outside the simulation itself:
the paper's scenario (n = 6, avoidance on, 20 s sampled every 0.5 s) with a
stabilizer_id, so that no stabilizer is computed, sent one at a time over one
kept-alive connection; per request the client's response time minus the
run's own summary.wall_time_ms. The bar: a median of at most 1.5 ms, with
the store's synchronous=FULL (the server's default).

Usage: bench/post_overhead.py [PATH/TO/formation-server] [--requests N]
(default build/release/server/formation-server, 300 requests after 30 of
warm-up). Exit status 1 when the median passes the bar. Figures:
docs/performance.md, "Around a simulation"."""
import argparse
import http.client
import json
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "integration"))
from server_process import Server  # noqa: E402

BAR_MS = 1.5


def scenario(stabilizer_id):
    return {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": [[1.5 * i - 3.75, -4.0] for i in range(6)]},
            "stabilizer_id": stabilizer_id,
            "duration": 20, "sample_interval": 0.5}


def post(conn, path, body):
    data = json.dumps(body).encode()
    begin = time.perf_counter()
    conn.request("POST", path, body=data, headers={"Content-Type": "application/json"})
    r = conn.getresponse()
    text = r.read()
    elapsed_ms = (time.perf_counter() - begin) * 1e3
    if r.status not in (200, 201):
        raise RuntimeError("%s answered %d: %s" % (path, r.status, text[:300]))
    return json.loads(text), elapsed_ms


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("server", nargs="?",
                        default=os.path.join(HERE, "..", "build", "release", "server",
                                             "formation-server"))
    parser.add_argument("--requests", type=int, default=300)
    args = parser.parse_args()
    server = Server(args.server)
    try:
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
        stabilizer, _ = post(conn, "/api/v1/stabilizers", {"transform": {"kind": "paper_hexagon"}})
        body = scenario(stabilizer["id"])
        outside, response, inside = [], [], []
        for k in range(30 + args.requests):
            run, elapsed = post(conn, "/api/v1/simulations", body)
            if run["status"] != "completed":
                raise RuntimeError("the run did not complete: %s" % json.dumps(run)[:300])
            if k >= 30:
                wall = run["summary"]["wall_time_ms"]
                outside.append(elapsed - wall)
                response.append(elapsed)
                inside.append(wall)
        conn.close()
    finally:
        server.stop()
    q = lambda xs, p: statistics.quantiles(xs, n=100)[p - 1]
    median = statistics.median(outside)
    print("POST /api/v1/simulations, the paper's scenario with a stabilizer_id, %d requests:"
          % args.requests)
    print("  response time      median %.2f ms, p90 %.2f ms" % (statistics.median(response),
                                                             q(response, 90)))
    print("  simulation (wall)  median %.2f ms" % statistics.median(inside))
    print("  outside it         median %.2f ms, p90 %.2f ms (bar: median <= %.1f ms)"
          % (median, q(outside, 90), BAR_MS))
    return 0 if median <= BAR_MS else 1


if __name__ == "__main__":
    sys.exit(main())
