#!/usr/bin/python3
"""Peak resident memory of single worst-case requests against a Release
formation-server with its default limits (the bar: none raises the peak RSS
by more than 512 MB). Each request runs alone; before it the kernel's
high-water mark is reset (/proc/PID/clear_refs, "5"), after it VmHWM minus
the RSS before is what the request added at its peak.

Usage: bench/peak_rss.py [PATH/TO/formation-server] [--quick]
(default build/release/server/formation-server). --quick runs the smaller
cases only. Exit status 1 when a request passed the bar. Figures:
docs/performance.md, "Peak memory of one request"."""
import asyncio
import http.client
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "integration"))
from server_process import Server  # noqa: E402

BAR_MIB = 512


def call(port, method, path, body=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=600)
    data = json.dumps(body).encode() if body is not None else None
    conn.request(method, path, body=data,
                 headers={"Content-Type": "application/json"} if data else {})
    r = conn.getresponse()
    size = 0
    while True:  # read as a client would, without keeping the body
        piece = r.read(1 << 20)
        if not piece:
            break
        size += len(piece)
        if size <= 1 << 20:
            first = piece if size == len(piece) else first + piece
    conn.close()
    text = first.decode(errors="replace") if size else ""
    return r.status, r.getheader("Location"), text, size


def status_kib(pid, key):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def measure(server, name, action):
    pid = server.proc.pid
    with open("/proc/%d/clear_refs" % pid, "w") as f:
        f.write("5")  # resets VmHWM to the current RSS
    before = status_kib(pid, "VmRSS")
    started = time.monotonic()
    detail = action()
    seconds = time.monotonic() - started
    peak = status_kib(pid, "VmHWM")
    added = (peak - before) / 1024.0
    print("%-44s %8.1f MiB  %7.1f s  %s" % (name, added, seconds, detail), flush=True)
    return added


def wait_done(port, location, seconds=1800):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        _, _, text, _ = call(port, "GET", location)
        doc = json.loads(text)
        if doc["status"] != "running":
            return doc
        time.sleep(0.5)
    raise TimeoutError(location)


def last_agent_first(n):
    return {"kind": "jacobi", "n": n, "order": [n - 1] + list(range(n - 1))}


def simulation(n, samples, dynamics):
    """A run of n agents with `samples` samples (samples × n ≤ the default
    --max-sample-agents, 2,000,000)."""
    interval = 0.01
    return {"transform": last_agent_first(n) if n > 6 else {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "regular_polygon", "n": n, "side": 1.0}},
            "dynamics": dynamics,
            "initial": {"positions": [[0.05 * i, 0.02 * (i % 7)] for i in range(n)]},
            "duration": round((samples - 1) * interval, 6), "sample_interval": interval}


def run_simulation(port, body):
    def action():
        status, location, text, _ = call(port, "POST", "/api/v1/simulations", body)
        if status not in (201, 202):
            raise RuntimeError("%d %s" % (status, text[:400]))
        doc = wait_done(port, location)
        action.location = location
        return "%s, %d samples" % (doc["status"], doc["samples"])
    return action


def get(port, path):
    def action():
        status, _, text, size = call(port, "GET", path)
        if status != 200:
            raise RuntimeError("%d %s" % (status, text[:400]))
        return "%d, %.1f MB" % (status, size / 1e6)
    return action


def replay(server, location):
    import websockets

    async def go():
        frames = 0
        async with websockets.connect(server.ws + location + "/stream?speed=max&fps=max",
                                      max_size=1 << 26) as ws:
            async for message in ws:
                frames += json.loads(message).get("type") == "frame"
        return frames

    return lambda: "%d frames" % asyncio.run(go())


def main():
    args = [a for a in sys.argv[1:] if a != "--quick"]
    quick = "--quick" in sys.argv[1:]
    binary = args[0] if args else os.path.join(HERE, "..", "build", "release", "server",
                                               "formation-server")
    server = Server(binary)
    port = server.port
    worst = 0.0
    try:
        print("%-44s %12s  %9s" % ("request", "peak added", "wall"))
        cases = [("double integrator, n = 10, 199,999 samples", 10, 199_999, "double")]
        if not quick:
            cases.append(("single integrator, n = 500, 4,000 samples", 500, 4000, "single"))
        for name, n, samples, dynamics in cases:
            run = run_simulation(port, simulation(n, samples, dynamics))
            worst = max(worst, measure(server, "POST simulation: " + name, run))
            location = run.location
            worst = max(worst, measure(server, "  GET trajectory (JSON)", get(port, location + "/trajectory")))
            worst = max(worst, measure(server, "  GET trajectory (CSV)",
                                       get(port, location + "/trajectory?format=csv")))
            worst = max(worst, measure(server, "  GET plot.svg", get(port, location + "/plot.svg")))
            worst = max(worst, measure(server, "  replay at speed max", replay(server, location)))
        if not quick:
            def transform():
                status, location, text, _ = call(port, "POST", "/api/v1/transforms",
                                                 last_agent_first(1000))
                transform.location = location
                return "%d" % status
            worst = max(worst, measure(server, "POST transform: Jacobi n = 1000", transform))
            worst = max(worst, measure(server, "  GET it", get(port, transform.location)))
            for _ in range(19):
                call(port, "POST", "/api/v1/transforms", last_agent_first(1000))
            worst = max(worst, measure(server, "GET /transforms?limit=20 (n = 1000 each)",
                                       get(port, "/api/v1/transforms?limit=20")))
            worst = max(worst, measure(server, "POST stabilizer: Jacobi n = 500 (unit step)",
                                       lambda: "%d" % call(port, "POST", "/api/v1/stabilizers", {
                                           "transform": last_agent_first(500)})[0]))
    finally:
        code, log = server.stop()
    print("largest: %.1f MiB (bar: %d MiB); server exit %d" % (worst, BAR_MIB, code))
    return 0 if worst <= BAR_MIB and code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
