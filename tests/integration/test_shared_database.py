"""Two formation-servers on one PostgreSQL database (--database), each with a
data directory of its own: what one creates, the other reads, lists, plots,
replays over WebSocket and deletes, and a restarted server finds it all.
A server whose database is unreachable refuses to start and says why.

The database is a fresh one on the throw-away cluster of the ctest fixture
postgres (deploy/postgres_cluster.sh), whose URL is in the file that
FORMATION_TEST_POSTGRES_URL_FILE names; it is created and dropped here with
psql. Usage: test_shared_database.py path/to/formation-server."""
import asyncio
import json
import os
import subprocess
import sys
import unittest
import uuid

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402
from test_server import call  # noqa: E402

SERVER = None  # path to the binary, from argv


def cluster_url():
    path = os.environ.get("FORMATION_TEST_POSTGRES_URL_FILE")
    if not path:
        raise RuntimeError("FORMATION_TEST_POSTGRES_URL_FILE is not set: run this through ctest")
    with open(path) as f:
        return f.read().strip()


def psql(url, sql):
    subprocess.run(["psql", "-v", "ON_ERROR_STOP=1", "-q", url, "-c", sql], check=True,
                   capture_output=True, text=True)


def scenario(stabilizer_id):
    return {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": [[1.5 * i - 3.75, -4.0] for i in range(6)]},
            "stabilizer_id": stabilizer_id, "duration": 5, "sample_interval": 0.5}


async def replay(ws_base, simulation_id):
    """The frames and the close code of a replay at full speed."""
    frames, close_code = [], None
    path = "/api/v1/simulations/%s/stream?speed=max&fps=max" % simulation_id
    async with websockets.connect(ws_base + path) as ws:
        try:
            while True:
                message = json.loads(await asyncio.wait_for(ws.recv(), 60))
                if message["type"] == "frame":
                    frames.append(message)
        except websockets.ConnectionClosed:
            pass
        await ws.wait_closed()
        close_code = ws.close_code
    return frames, close_code


class SharedDatabase(unittest.TestCase):
    def setUp(self):
        self.cluster = cluster_url()
        self.name = "formation_it_" + uuid.uuid4().hex[:12]
        psql(self.cluster, "CREATE DATABASE " + self.name)
        self.url = self.cluster.rsplit("/", 1)[0] + "/" + self.name
        self.servers = []

    def tearDown(self):
        for s in self.servers:
            code, log = s.stop()
            self.assertEqual(code, 0, log)
        psql(self.cluster, "DROP DATABASE IF EXISTS %s WITH (FORCE)" % self.name)

    def start(self):
        server = Server(SERVER, "--database", self.url)
        self.servers.append(server)
        return server

    def test_what_one_server_creates_the_other_reads_replays_and_deletes(self):
        a, b = self.start(), self.start()
        status, _, transform = call(a.base, "POST", "/api/v1/transforms",
                                    {"kind": "paper_hexagon"})
        self.assertEqual(status, 201, transform)
        status, _, read = call(b.base, "GET", "/api/v1/transforms/" + transform["id"])
        self.assertEqual((status, read), (200, transform))

        status, _, stabilizer = call(b.base, "POST", "/api/v1/stabilizers",
                                     {"transform_id": transform["id"]})
        self.assertEqual(status, 201, stabilizer)
        status, _, run = call(a.base, "POST", "/api/v1/simulations", scenario(stabilizer["id"]))
        self.assertEqual(status, 201, run)
        self.assertEqual(run["status"], "completed")

        status, _, seen = call(b.base, "GET", "/api/v1/simulations/" + run["id"])
        self.assertEqual((status, seen["status"]), (200, "completed"))
        status, _, trajectory = call(b.base, "GET",
                                     "/api/v1/simulations/%s/trajectory" % run["id"])
        self.assertEqual(status, 200)
        self.assertEqual(len(trajectory["t"]), 11)  # 0, 0.5, …, 5
        status, headers, svg = call(b.base, "GET", "/api/v1/simulations/%s/plot.svg" % run["id"])
        self.assertEqual(status, 200)
        self.assertTrue(svg.lstrip().startswith("<svg") or svg.lstrip().startswith("<?xml"))

        frames, code = asyncio.run(replay(b.ws, run["id"]))
        self.assertEqual(code, 1000)
        self.assertEqual([f["t"] for f in frames], trajectory["t"])

        status, _, listed = call(b.base, "GET", "/api/v1/transforms")
        self.assertEqual(status, 200)
        self.assertIn(transform["id"], [i["id"] for i in listed["items"]])
        status, _, read = call(a.base, "GET", "/api/v1/stabilizers/" + stabilizer["id"])
        self.assertEqual((status, read["d"]), (200, stabilizer["d"]))

        status, _, _ = call(b.base, "DELETE", "/api/v1/simulations/" + run["id"])
        self.assertEqual(status, 204)
        status, _, _ = call(a.base, "GET", "/api/v1/simulations/" + run["id"])
        self.assertEqual(status, 404)
        status, _, ready = call(a.base, "GET", "/readyz")
        self.assertEqual((status, ready), (200, {"status": "ready"}))

    def test_a_restarted_server_finds_what_it_stored(self):
        first = self.start()
        status, _, formation = call(first.base, "POST", "/api/v1/formations",
                                    {"shape": {"kind": "regular_polygon", "n": 5, "side": 1}})
        self.assertEqual(status, 201, formation)
        code, log = first.stop()
        self.servers.remove(first)
        self.assertEqual(code, 0, log)
        second = self.start()
        status, _, read = call(second.base, "GET", "/api/v1/formations/" + formation["id"])
        self.assertEqual((status, read), (200, formation))

    def test_an_unreachable_database_stops_the_start(self):
        with self.assertRaises(RuntimeError) as refused:
            Server(SERVER, "--database", "postgresql://postgres@127.0.0.1:1/none?connect_timeout=2")
        self.assertIn("cannot connect to the database", str(refused.exception))

    def test_a_database_that_is_not_a_url_is_refused(self):
        with self.assertRaises(RuntimeError) as refused:
            Server(SERVER, "--database", "/tmp/some.sqlite")
        self.assertIn("postgresql:// URL", str(refused.exception))


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main()
