#!/usr/bin/env python3
"""Integration test of formation-server's Foxglove WebSocket endpoint
(GET /foxglove, subprotocol foxglove.websocket.v1), spoken to by a client
nobody here wrote: @foxglove/ws-protocol's FoxgloveClient over ws, in
foxglove/client.mjs (run beside the node_modules that FORMATION_NODE_MODULES
names, which ctest's fixture npm_tools installs: npm_tools.py).
Standard library only. Run: test_foxglove.py PATH/TO/formation-server"""
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import unittest
import urllib.parse
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402
from npm_tools import NodeScript  # noqa: E402

SERVER = None  # path to the binary, from argv
CLIENT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "foxglove", "client.mjs")
TOPICS = ["/formation/agents", "/formation/desired", "/formation/metrics", "/formation/poses"]
N = 6
RUN = {"transform": {"kind": "paper_hexagon"},
       "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
       "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(N)]},
       "duration": 4, "sample_interval": 0.1}


def call(base, method, path, body=None):
    """(status, parsed JSON body)"""
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(req, timeout=60) as r:
        return r.status, json.loads(r.read().decode())


def upgrade_status(port, target):
    """The status line and body answered to a WebSocket upgrade of target."""
    request = ("GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: Upgrade\r\nUpgrade: websocket\r\n"
               "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
               "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n" % target)
    chunks = []
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(request.encode())
        while True:  # a rejected upgrade is answered, then the connection closed
            chunk = s.recv(65536)
            if not chunk:
                break
            chunks.append(chunk)
    text = b"".join(chunks).decode(errors="replace")
    head, _, body = text.partition("\r\n\r\n")
    return head.split("\r\n", 1)[0], body


class FoxgloveTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="formation-foxglove-")
        cls.server = None
        cls.script = None
        try:
            cls.prepare()
        except BaseException:  # unittest skips tearDownClass then: no server left behind
            cls.tearDownClass()
            raise

    @classmethod
    def prepare(cls):
        # ESM imports resolve from the script's directory, not NODE_PATH:
        # the client runs from a copy beside the fixture's node_modules.
        cls.script = NodeScript(CLIENT)
        data = os.path.join(cls.tmp, "data")
        os.mkdir(data)
        cls.server = Server(SERVER, data_dir=data)
        status, cls.stored = call(cls.server.base, "POST", "/api/v1/simulations", RUN)
        assert status == 201, cls.stored
        _, trajectory = call(cls.server.base, "GET", "/api/v1/simulations/%s/trajectory" % cls.stored["id"])
        cls.samples = len(trajectory["t"])

    @classmethod
    def tearDownClass(cls):
        try:
            if cls.server is not None and cls.server.proc.poll() is None:
                code, log = cls.server.stop()
                assert code == 0, log
        finally:
            if cls.script is not None:
                cls.script.close()
            shutil.rmtree(cls.tmp, ignore_errors=True)

    def watch(self, query, *flags):
        """What the client saw of ws://…/foxglove?query."""
        url = "ws://127.0.0.1:%d/foxglove?%s" % (self.server.port, query)
        done = subprocess.run(self.script.command(url, *flags), capture_output=True, text=True,
                              timeout=120)
        self.assertEqual(done.returncode, 0, done.stdout + done.stderr)
        return json.loads(done.stdout)

    def assertWatchedRun(self, seen):
        """Handshake, advertisement, decoded messages of every channel, summary."""
        self.assertEqual(seen["errors"], [])
        self.assertEqual(seen["protocol"], "foxglove.websocket.v1")
        info = seen["serverInfo"]
        self.assertEqual(info["name"], "formation-server")
        self.assertIsInstance(info["capabilities"], list)
        self.assertTrue(all(isinstance(v, str) for v in info["metadata"].values()), info)
        channels = {c["topic"]: c for c in seen["channels"]}
        self.assertEqual(sorted(channels), TOPICS)
        for c in channels.values():
            self.assertEqual((c["encoding"], c["schemaEncoding"]), ("json", "jsonschema"))
            self.assertEqual(json.loads(c["schema"])["title"], c["schemaName"])
        self.assertEqual(channels["/formation/poses"]["schemaName"], "foxglove.PosesInFrame")
        for topic in TOPICS:
            self.assertGreater(seen["counts"].get(topic, 0), 0, topic)
        self.assertEqual(seen["failures"], [])
        self.assertTrue(seen["monotonic"])
        self.assertEqual(seen["agents"], {t: [N] for t in TOPICS if t != "/formation/metrics"})
        last = seen["statuses"][-1]
        self.assertEqual((last["level"], last["id"]), (0, "summary"), last)
        self.assertIn("stop completed", last["message"])
        self.assertEqual(seen["close"]["code"], 1000)
        return last

    def test_replay(self):
        seen = self.watch("simulation=%s&speed=max" % self.stored["id"])
        last = self.assertWatchedRun(seen)
        self.assertEqual(seen["serverInfo"]["metadata"]["simulation_id"], self.stored["id"])
        self.assertIn(self.stored["id"], last["message"])
        # At speed "max" nothing is skipped, and the run starts shortly after
        # the first subscription: every channel sees every stored sample.
        for topic in ("/formation/agents", "/formation/desired", "/formation/metrics",
                      "/formation/poses"):
            self.assertEqual(seen["counts"][topic], self.samples, topic)
        self.assertEqual([s["level"] for s in seen["statuses"]], [0])

    def test_live_with_errors_along_the_way(self):
        seen = self.watch("start=%s&speed=4" % urllib.parse.quote(json.dumps(RUN), safe=""),
                          "--probe-errors")
        last = self.assertWatchedRun(seen)
        errors = [s["message"] for s in seen["statuses"] if s["level"] == 2]
        self.assertEqual(len(errors), 7, seen["statuses"])
        for expected in ("frobnicate", "not valid JSON", "binary", "channelId", "in use",
                         "unknown field /subscriptions/0/topic", "nests deeper than 64 levels"):
            self.assertTrue(any(expected in e for e in errors), (expected, errors))
        started = [s for s in seen["statuses"] if s.get("id") == "started"]
        self.assertEqual(len(started), 1, seen["statuses"])
        run_id = started[0]["message"].split()[1]
        self.assertIn(run_id, last["message"])
        _, doc = call(self.server.base, "GET", "/api/v1/simulations/" + run_id)
        self.assertEqual((doc["status"], doc["source"]), ("completed", "stream"))

    def test_unknown_simulation_is_an_error_status_then_1008(self):
        seen = self.watch("simulation=si_missing")
        self.assertEqual(seen["counts"], {})
        self.assertEqual([s["level"] for s in seen["statuses"]], [2], seen["statuses"])
        self.assertIn("si_missing", seen["statuses"][0]["message"])
        self.assertEqual(seen["close"]["code"], 1008)

    def test_bad_query_is_refused_before_the_upgrade(self):
        body = urllib.parse.quote(json.dumps(RUN), safe="")
        for query, status in (("", 400), ("?speed=2", 400), ("?simulation=", 400),
                              ("?simulation=a&start=" + body, 400), ("?start=not%20json", 400),
                              ("?simulation=a&speed=fast", 400), ("?start=%s&fps=0" % body, 400),
                              ("?simulation=a&speed=1e-12", 400), ("?simulation=a&fps=20000", 400),
                              ("?start=" + "%5B" * 100 + "%5D" * 100, 400)):
            line, text = upgrade_status(self.server.port, "/foxglove" + query)
            self.assertEqual(line.split(" ")[:2], ["HTTP/1.1", str(status)], (query, line))
            self.assertEqual(json.loads(text)["status"], status, text)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
