#!/usr/bin/python3
"""A restart after every kind of document the server stores: transforms of
each kind, single and double stabilizers, a formation, simulations that
completed, diverged, failed, were cancelled, and a live stream's run with a
formation switch (segments). Everything is read before a SIGTERM and again
after a start on the same data directory, and must read back the same: the
documents, the listing, each trajectory (JSON and CSV), its plot and its
replay. Run: test_restart.py PATH/TO/formation-server"""
import asyncio
import http.client
import json
import os
import shutil
import sys
import tempfile
import time
import unittest

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402

SERVER = None  # path to the binary, from argv


def call(port, method, path, body=None, timeout=60):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        headers = {"Content-Type": "application/json"} if body is not None else {}
        conn.request(method, path, None if body is None else json.dumps(body), headers)
        r = conn.getresponse()
        return r.status, r.read().decode()
    finally:
        conn.close()


def line_start(n=6):
    return [[1.5 * i - 3.75, -4.0] for i in range(n)]


def hexagon_run(duration=4.0, sample_interval=0.1, **extra):
    body = {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": line_start()},
            "duration": duration, "sample_interval": sample_interval}
    body.update(extra)
    return body


def slow_run(duration=100000):
    """40 agents with avoidance: about a second of computing per 300 s of
    duration (Release), at most 1,000 samples: the given pairing's stiff
    loop (the default matched one runs ten times faster)."""
    n = 40
    return {"transform": {"kind": "jacobi", "n": n}, "pairing": "given",
            "formation": {"shape": {"kind": "regular_polygon", "n": n, "side": 1.0}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"random": {"seed": 3, "radius": 10}},
            "duration": duration, "sample_interval": max(1, duration / 1000)}


async def read_all(url, first=None, later=None, after_t=0.0, timeout=60):
    """Every message of a stream read to its close: `first` is sent at once,
    `later` once a frame with t >= after_t has arrived."""
    got = []
    async with websockets.connect(url, max_size=None) as ws:
        if first is not None:
            await ws.send(json.dumps(first))
        try:
            while True:
                m = json.loads(await asyncio.wait_for(ws.recv(), timeout))
                got.append(m)
                if later is not None and m.get("type") == "frame" and m["t"] >= after_t:
                    await ws.send(json.dumps(later))
                    later = None
        except websockets.ConnectionClosed:
            pass
    return got


class Restart(unittest.TestCase):
    def setUp(self):
        self.data = tempfile.mkdtemp(prefix="formation-restart-")

    def tearDown(self):
        shutil.rmtree(self.data, ignore_errors=True)

    def created(self, port, path, body):
        status, text = call(port, "POST", path, body)
        self.assertEqual(status, 201, "%s: %s" % (path, text))
        return json.loads(text)

    def wait_done(self, port, sim_id, seconds=60):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            doc = json.loads(call(port, "GET", "/api/v1/simulations/" + sim_id)[1])
            if doc["status"] != "running":
                return doc
            time.sleep(0.05)
        self.fail("simulation %s still running after %g s" % (sim_id, seconds))

    def run_to_end(self, port, body):
        """A simulation answered 201, or 202 and then waited for."""
        status, text = call(port, "POST", "/api/v1/simulations", body)
        self.assertIn(status, (201, 202), text)
        return self.wait_done(port, json.loads(text)["id"])

    def background(self, port, body):
        status, text = call(port, "POST", "/api/v1/simulations", body)
        self.assertEqual(status, 202, text)
        return json.loads(text)["id"]

    def store_every_kind(self, port):
        """Creates one document of each kind; returns {(kind, id): status}
        for the simulations and the ids of the others by kind."""
        ids = {"transforms": [], "stabilizers": [], "formations": [], "simulations": []}
        for spec in ({"kind": "matrix", "matrix": [[2, 1], [1, [3, 1]]]},
                     {"kind": "jacobi", "n": 6, "masses": [1, 2, 3, 4, 5, 6], "name": "chain"},
                     {"kind": "paper_hexagon", "weights": [1, 1, 1, 1, 1, [0, 2]]}):
            ids["transforms"].append(self.created(port, "/api/v1/transforms", spec)["id"])
        jacobi_id = ids["transforms"][1]
        single = self.created(port, "/api/v1/stabilizers", {"transform_id": jacobi_id})
        double = self.created(port, "/api/v1/stabilizers",
                              {"transform": {"kind": "paper_hexagon"}, "dynamics": "double"})
        ids["stabilizers"] += [single["id"], double["id"]]
        formation = self.created(port, "/api/v1/formations",
                                 {"shape": {"kind": "regular_polygon", "n": 6, "side": 2}})
        ids["formations"].append(formation["id"])

        statuses = {}
        done = self.run_to_end(port, hexagon_run())
        statuses[done["id"]] = "completed"
        by_ids = self.run_to_end(port, {
            "stabilizer_id": double["id"], "formation_id": formation["id"],
            "dynamics": "double", "initial": {"positions": line_start()},
            "duration": 3, "sample_interval": 0.1})
        statuses[by_ids["id"]] = "completed"
        # the caller's own unstable gains: the run diverges
        diverged = self.run_to_end(port, {
            "transform_id": jacobi_id, "formation_id": formation["id"],
            "d": [-1] * 6, "initial": {"positions": line_start()},
            "duration": 200, "sample_interval": 1})
        statuses[diverged["id"]] = "diverged"
        # over --max-compute-seconds in the background: failed, no trajectory
        failed = self.background(port, slow_run())
        # cancelled by its client once it integrates: what it computed is kept
        cancelled = self.background(port, slow_run())
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and json.loads(
                call(port, "GET", "/api/v1/simulations/" + cancelled)[1])["progress"] == 0:
            time.sleep(0.05)
        status, text = call(port, "DELETE", "/api/v1/simulations/" + cancelled)
        self.assertEqual((status, json.loads(text)["status"]), (200, "cancelled"), text)
        statuses[cancelled] = "cancelled"
        self.assertEqual(self.wait_done(port, failed)["status"], "failed")
        statuses[failed] = "failed"
        # a live stream with a formation switch: a run of two segments
        messages = asyncio.run(read_all(
            "ws://127.0.0.1:%d/api/v1/stream" % port,
            {"type": "start", "speed": 8, "fps": 30, "simulation": hexagon_run(duration=4)},
            {"type": "retarget",
             "formation": {"shape": {"kind": "regular_polygon", "n": 6, "side": 3}}},
            after_t=1.0))
        self.assertEqual(messages[-1]["type"], "summary", messages[-1])
        streamed = messages[-1]["simulation_id"]
        statuses[streamed] = "completed"
        ids["simulations"] = list(statuses)
        return ids, statuses, streamed

    def read_everything(self, port, ids):
        """Every read of every stored document, by path."""
        out = {}

        def read(path):
            status, text = call(port, "GET", path)
            out[path] = (status, text)

        for kind, kind_ids in ids.items():
            for i in kind_ids:
                read("/api/v1/%s/%s" % (kind, i))
        read("/api/v1/transforms?limit=100")
        for i in ids["simulations"]:
            read("/api/v1/simulations/%s/trajectory" % i)
            read("/api/v1/simulations/%s/trajectory?format=csv" % i)
            read("/api/v1/simulations/%s/plot.svg" % i)
            if out["/api/v1/simulations/%s/trajectory" % i][0] == 200:
                out["replay " + i] = asyncio.run(read_all(
                    "ws://127.0.0.1:%d/api/v1/simulations/%s/stream?speed=max&fps=max"
                    % (port, i)))
        return out

    def test_every_stored_document_reads_back_the_same_after_a_restart(self):
        # 8 s of computing: a slow run's own stabilizer (its setup, before the
        # 202) takes about 2 s in the sanitizer build, more when the tests
        # run two at a time; the run itself reaches the limit later.
        with Server(SERVER, "--max-compute-seconds", "8", "--sync-budget-ms", "1000",
                    data_dir=self.data) as server:
            ids, statuses, streamed = self.store_every_kind(server.port)
            before = self.read_everything(server.port, ids)
            code, log = server.stop()
            self.assertEqual(code, 0, log[-3000:])
        # what was read is what each kind should be
        for i, expected in statuses.items():
            status, text = before["/api/v1/simulations/" + i]
            self.assertEqual((status, json.loads(text)["status"]), (200, expected), text)
        stream_doc = json.loads(before["/api/v1/simulations/" + streamed][1])
        self.assertEqual(len(stream_doc["segments"]), 2, stream_doc)
        self.assertEqual(stream_doc["source"], "stream")
        with_trajectory = [i for i in statuses if statuses[i] != "failed"]
        for i in with_trajectory:
            self.assertEqual(before["/api/v1/simulations/%s/trajectory" % i][0], 200, i)
            self.assertEqual(before["/api/v1/simulations/%s/plot.svg" % i][0], 200, i)
            replay = before["replay " + i]
            self.assertEqual(replay[-1]["type"], "summary", replay[-1])
            self.assertGreater(len(replay), 2)
        failed = [i for i in statuses if statuses[i] == "failed"]
        self.assertEqual(before["/api/v1/simulations/%s/trajectory" % failed[0]][0], 409)
        listing = json.loads(before["/api/v1/transforms?limit=100"][1])
        self.assertEqual(sorted(t["id"] for t in listing["items"]), sorted(ids["transforms"]))

        with Server(SERVER, data_dir=self.data) as server:
            after = self.read_everything(server.port, ids)
            code, log = server.stop()
            self.assertEqual(code, 0, log[-3000:])
        self.assertEqual(sorted(after), sorted(before))
        for path in before:
            self.assertEqual(after[path], before[path], path)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
