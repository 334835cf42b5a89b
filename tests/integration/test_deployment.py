"""The reference deployment (deploy/deployment.py): PostgreSQL, two replicas
and nginx in front, on loopback ports. Resources created through nginx or
through one replica are read through the other; nginx spreads requests over
both (each /metrics names its replica); a replay streams through nginx; a
body past the replicas' --max-body gets their 413 problem document (from
nginx, which holds the same limit); both replicas exit 0.

Usage: test_deployment.py path/to/formation-server."""
import asyncio
import json
import os
import shutil
import sys
import tempfile
import unittest


HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "deploy"))
import deployment  # noqa: E402
from test_server import call  # noqa: E402
from test_shared_database import replay, replay_url, scenario  # noqa: E402

SERVER = None  # path to the binary, from argv


class Deployment(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.state = tempfile.mkdtemp(prefix="formation-deployment-")
        cls.deployment = deployment.start(cls.state, replicas=2, server=SERVER)
        cls.front = cls.deployment["url"]
        cls.replicas = ["http://127.0.0.1:%d" % r["port"] for r in cls.deployment["replicas"]]

    @classmethod
    def tearDownClass(cls):
        codes = deployment.stop(cls.state)
        shutil.rmtree(cls.state, ignore_errors=True)
        assert codes == {"replica-1": 0, "replica-2": 0}, codes

    def test_resources_go_through_any_replica(self):
        status, _, transform = call(self.front, "POST", "/api/v1/transforms",
                                    {"kind": "paper_hexagon"})
        self.assertEqual(status, 201, transform)
        for replica in self.replicas:
            status, _, read = call(replica, "GET", "/api/v1/transforms/" + transform["id"])
            self.assertEqual((status, read), (200, transform), replica)
        status, _, stabilizer = call(self.replicas[0], "POST", "/api/v1/stabilizers",
                                     {"transform_id": transform["id"]})
        self.assertEqual(status, 201, stabilizer)
        status, _, run = call(self.replicas[1], "POST", "/api/v1/simulations",
                              scenario(stabilizer["id"]))
        self.assertEqual((status, run.get("status")), (201, "completed"), run)
        status, _, trajectory = call(self.replicas[0], "GET",
                                     "/api/v1/simulations/%s/trajectory" % run["id"])
        self.assertEqual(status, 200)

        ws_front = self.front.replace("http://", "ws://")
        frames, code = asyncio.run(replay(replay_url(ws_front, run["id"])))
        self.assertEqual(code, 1000)
        self.assertEqual([f["t"] for f in frames], trajectory["t"])

        status, _, _ = call(self.front, "DELETE", "/api/v1/simulations/" + run["id"])
        self.assertEqual(status, 204)
        for replica in self.replicas:
            status, _, _ = call(replica, "GET", "/api/v1/simulations/" + run["id"])
            self.assertEqual(status, 404, replica)

    def test_nginx_spreads_requests_over_both_replicas(self):
        for replica, name in zip(self.replicas, ("replica-1", "replica-2")):
            status, _, text = call(replica, "GET", "/metrics")
            self.assertEqual(status, 200)
            self.assertIn('formation_simulations_running{replica="%s"}' % name, text)
        seen = set()
        for _ in range(20):
            status, _, text = call(self.front, "GET", "/metrics")
            self.assertEqual(status, 200)
            for name in ("replica-1", "replica-2"):
                if 'formation_simulations_running{replica="%s"}' % name in text:
                    seen.add(name)
        self.assertEqual(seen, {"replica-1", "replica-2"})

    def test_an_overlong_body_gets_the_413_problem(self):
        body = json.dumps({"kind": "jacobi", "n": 6, "pad": "x" * (9 << 20)}).encode()
        status, headers, problem = call(self.front, "POST", "/api/v1/transforms", raw=body)
        self.assertEqual(status, 413)
        self.assertEqual(headers.get("Content-Type"), "application/problem+json")
        self.assertEqual(problem["type"], "urn:formation:problem:body-too-large")

    def test_readiness_through_nginx(self):
        status, _, ready = call(self.front, "GET", "/readyz")
        self.assertEqual((status, ready), (200, {"status": "ready"}))


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main()
