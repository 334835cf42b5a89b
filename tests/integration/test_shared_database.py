"""Two formation-servers on one PostgreSQL database (--database), each with a
data directory of its own: what one creates, the other reads, lists, plots,
replays over WebSocket and deletes, and a restarted server finds it all. A
run computing on one shows its progress on the other, which can cancel it;
the runs of a server killed midway are stored interrupted by the other once
their leases expire.
A server whose database is unreachable refuses to start and says why; one
whose database goes away is alive but not ready.

The database is a fresh one on the throw-away cluster of the ctest fixture
postgres (deploy/postgres_cluster.sh), whose URL is in the file that
FORMATION_TEST_POSTGRES_URL_FILE names; it is created and dropped here with
psql. Usage: test_shared_database.py path/to/formation-server."""
import asyncio
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import uuid

import websockets

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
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


async def replay(url):
    """The frames and the close code of the replay at `url` (ws://…)."""
    frames = []
    async with websockets.connect(url) as ws:
        try:
            while True:
                message = json.loads(await asyncio.wait_for(ws.recv(), 60))
                if message["type"] == "frame":
                    frames.append(message)
        except websockets.ConnectionClosed:
            pass
        await ws.wait_closed()
        return frames, ws.close_code


def replay_url(ws_base, simulation_id):
    return ws_base + "/api/v1/simulations/%s/stream?speed=max&fps=max" % simulation_id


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

    def start(self, *flags):
        """A server on the test's database, named replica-1, replica-2, … in
        the order started (servers that share a database need names of
        their own), with leases of a second."""
        name = "replica-%d" % (len(self.servers) + 1)
        server = Server(SERVER, "--database", self.url, "--replica-name", name,
                        "--lease-seconds", "1", *flags)
        self.servers.append(server)
        return server

    def long_run(self, server):
        """A run of 100,000 simulated seconds started through `server`: its
        Location."""
        body = scenario(None)
        del body["stabilizer_id"]
        body["duration"], body["sample_interval"] = 100000, 1
        status, headers, run = call(server.base, "POST", "/api/v1/simulations", body)
        self.assertEqual(status, 202, run)
        return headers["Location"]

    def wait_for(self, server, location, done, seconds=20):
        """The run's document as `server` shows it, once done(document)."""
        deadline = time.monotonic() + seconds
        while True:
            status, _, doc = call(server.base, "GET", location)
            self.assertEqual(status, 200, doc)
            if done(doc) or time.monotonic() > deadline:
                return doc
            time.sleep(0.05)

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

        frames, code = asyncio.run(replay(replay_url(b.ws, run["id"])))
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

    def test_a_run_computing_on_one_server_is_followed_and_cancelled_through_another(self):
        a = self.start("--sync-budget-ms", "0")
        location = self.long_run(a)
        b = self.start()  # its start-up leaves a's run alone
        seen = self.wait_for(b, location, lambda doc: doc["progress"] > 0)
        self.assertEqual(seen["status"], "running", seen)
        self.assertGreater(seen["progress"], 0, "b shows the progress a stores with its lease")
        status, _, cancelled = call(b.base, "DELETE", location)
        self.assertEqual((status, cancelled["status"]), (200, "cancelled"), cancelled)
        self.assertGreater(cancelled["samples"], 0)
        status, _, read = call(a.base, "GET", location)
        self.assertEqual((status, read["status"]), (200, "cancelled"))
        status, _, _ = call(b.base, "DELETE", location)
        self.assertEqual(status, 204)
        status, _, _ = call(a.base, "GET", location)
        self.assertEqual(status, 404)

    def test_the_runs_of_a_server_killed_midway_are_interrupted_by_another(self):
        a, b = self.start("--sync-budget-ms", "0"), self.start()
        location = self.long_run(a)
        self.wait_for(b, location, lambda doc: doc["progress"] > 0)
        a.stop(signal.SIGKILL)
        self.servers.remove(a)
        killed = time.monotonic()
        doc = self.wait_for(b, location, lambda doc: doc["status"] != "running")
        self.assertEqual(doc["status"], "interrupted", doc)
        self.assertEqual(doc["detail"], "the server stopped while this simulation was running")
        # a lease of a second, renewed every quarter of it
        self.assertLess(time.monotonic() - killed, 10)
        status, _, _ = call(b.base, "DELETE", location)
        self.assertEqual(status, 204)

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

    def test_readiness_follows_the_database(self):
        """On a cluster of its own, stopped under the server: /readyz turns
        503 and says why, /healthz (liveness) stays 200."""
        directory = tempfile.mkdtemp(prefix="formation-pg-")
        cluster_script = os.path.join(ROOT, "deploy", "postgres_cluster.sh")
        try:
            subprocess.run([cluster_script, "start", directory], check=True,
                           stdout=subprocess.DEVNULL)
            with open(os.path.join(directory, "url")) as f:
                server = Server(SERVER, "--database", f.read().strip())
            self.servers.append(server)
            status, _, ready = call(server.base, "GET", "/readyz")
            self.assertEqual((status, ready), (200, {"status": "ready"}))
            subprocess.run([cluster_script, "stop", directory], check=True)
            status, headers, problem = call(server.base, "GET", "/readyz")
            self.assertEqual(status, 503, problem)
            self.assertIn("the store does not take writes", problem["detail"])
            self.assertEqual(headers.get("Retry-After"), "1")
            status, _, alive = call(server.base, "GET", "/healthz")
            self.assertEqual((status, alive), (200, {"status": "ok"}))
        finally:
            subprocess.run([cluster_script, "stop", directory], check=False)
            shutil.rmtree(directory, ignore_errors=True)

    def test_an_unreachable_database_stops_the_start(self):
        with self.assertRaises(RuntimeError) as refused:
            Server(SERVER, "--database", "postgresql://postgres@127.0.0.1:1/none?connect_timeout=2")
        self.assertIn("cannot connect to the database", str(refused.exception))

    def test_a_database_that_is_not_a_url_is_refused(self):
        with self.assertRaises(RuntimeError) as refused:
            Server(SERVER, "--database", "/tmp/some.sqlite")
        self.assertIn("postgresql:// URL", str(refused.exception))

    def test_names_leases_and_sweep_limits_out_of_range_are_refused(self):
        for flags, said in ((("--lease-seconds", "0.05"), "--lease-seconds"),
                            (("--sweep-workers", "257"), "--sweep-workers"),
                            (("--max-sweep-runs", "0"), "--max-sweep-runs"),
                            (("--lease-seconds", "3601"), "--lease-seconds"),
                            (("--replica-name", "a b"), "--replica-name"),
                            (("--replica-name", "x" * 65), "--replica-name")):
            with self.assertRaises(RuntimeError) as refused:
                Server(SERVER, "--database", self.url, *flags)
            self.assertIn(said, str(refused.exception), flags)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main()
