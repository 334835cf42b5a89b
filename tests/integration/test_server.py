#!/usr/bin/env python3
"""Integration tests of formation-server: the real binary on port 0 in a
temporary data directory, spoken to over real HTTP (Python's standard
library only). Run: test_server.py PATH/TO/formation-server"""
import http.client
import json
import os
import shutil
import signal
import socket
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402

SERVER = None  # path to the binary, from argv


def call(base, method, path, body=None, content_type="application/json", raw=None):
    """(status, headers, parsed body or text)"""
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    req = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", content_type)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            status, headers, text = r.status, r.headers, r.read().decode()
    except urllib.error.HTTPError as e:
        status, headers, text = e.code, e.headers, e.read().decode()
    kind = headers.get("Content-Type", "")
    parsed = json.loads(text) if "json" in kind and text else text
    return status, headers, parsed


def raw_exchange(port, request_bytes):
    """Send bytes as they are; return the status line and the rest."""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(request_bytes)
        chunks = []
        while True:
            try:
                chunk = s.recv(65536)
            except socket.timeout:
                break
            if not chunk:
                break
            chunks.append(chunk)
            if b"\r\n\r\n" in b"".join(chunks) and b"}" in chunk:
                break
    text = b"".join(chunks).decode(errors="replace")
    return text.split("\r\n", 1)[0], text


class ServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, "--max-body", "65536", "--max-header", "4096")
        cls.base = cls.server.base

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def assertProblem(self, status, headers, body, expected):
        self.assertEqual(status, expected, body)
        self.assertEqual(headers["Content-Type"], "application/problem+json")
        for key in ("type", "title", "status", "detail"):
            self.assertIn(key, body)
        self.assertEqual(body["status"], expected)

    def test_healthz(self):
        status, headers, body = call(self.base, "GET", "/healthz")
        self.assertEqual((status, body), (200, {"status": "ok"}))

    def test_transforms_lifecycle(self):
        status, headers, t = call(self.base, "POST", "/api/v1/transforms",
                                  {"kind": "jacobi", "n": 6, "masses": [1, 2, 3, 4, 5, 6]})
        self.assertEqual(status, 201, t)
        self.assertEqual(headers["Location"], "/api/v1/transforms/" + t["id"])
        self.assertEqual(t["n"], 6)
        self.assertEqual(len(t["matrix"]), 6)
        status, _, again = call(self.base, "GET", headers["Location"])
        self.assertEqual((status, again), (200, t))
        status, _, page = call(self.base, "GET", "/api/v1/transforms?limit=500")
        self.assertIn(t["id"], [item["id"] for item in page["items"]])
        self.assertEqual(call(self.base, "DELETE", headers["Location"])[0], 204)
        self.assertProblem(*call(self.base, "GET", headers["Location"]), 404)

    def test_stabilizer_verify_formation_simulation_potential(self):
        _, _, t = call(self.base, "POST", "/api/v1/transforms", {"kind": "paper_hexagon"})
        status, _, s = call(self.base, "POST", "/api/v1/stabilizers",
                            {"transform_id": t["id"], "rate": 1})
        self.assertEqual(status, 201, s)
        self.assertTrue(s["stable"])
        self.assertAlmostEqual(s["min_real_part"], 1.0, places=6)
        self.assertEqual(call(self.base, "GET", "/api/v1/stabilizers/" + s["id"])[2], s)
        status, _, v = call(self.base, "POST", "/api/v1/stabilizers/verify",
                            {"transform_id": t["id"], "d": s["d"], "pairing": s["pairing"]})
        self.assertEqual(status, 200, v)
        self.assertTrue(v["stable"])
        status, _, f = call(self.base, "POST", "/api/v1/formations",
                            {"shape": {"kind": "paper_hexagon", "side": 2}})
        self.assertEqual(status, 201, f)
        self.assertEqual(call(self.base, "GET", "/api/v1/formations/" + f["id"])[2], f)
        start = [[1.5 * i - 3.0, -4.0] for i in range(6)]
        status, headers, run = call(self.base, "POST", "/api/v1/simulations", {
            "transform_id": t["id"], "formation_id": f["id"],
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": start}, "duration": 20, "sample_interval": 0.5})
        self.assertEqual(status, 201, run)
        self.assertEqual(run["status"], "completed")
        self.assertLess(run["summary"]["final_error"], 1e-5)
        self.assertGreater(run["summary"]["min_distance"], 0.4)
        status, _, traj = call(self.base, "GET", headers["Location"] + "/trajectory")
        self.assertEqual(len(traj["t"]), 41)
        self.assertEqual(len(traj["z"][0]), 6)
        status, headers, csv = call(self.base, "GET", headers["Location"] + "/trajectory?format=csv")
        self.assertEqual(headers["Content-Type"], "text/csv")
        self.assertEqual(len(csv.strip().split("\n")), 1 + 41 * 6)
        status, _, p = call(self.base, "POST", "/api/v1/potential", {
            "transform_id": t["id"], "positions": start,
            "avoidance": {"detection_radius": 2, "avoidance_radius": 0.4}})
        self.assertEqual(status, 200, p)
        self.assertEqual(len(p["p_z"]), 6)

    def test_error_classes(self):
        self.assertProblem(*call(self.base, "POST", "/api/v1/transforms", raw=b'{"kind":'), 400)
        self.assertProblem(*call(self.base, "GET", "/api/v1/nothing"), 404)
        status, headers, body = call(self.base, "DELETE", "/api/v1/transforms")
        self.assertProblem(status, headers, body, 405)
        self.assertEqual(headers["Allow"], "GET, POST")
        # a method no route implements is the server's limit, not the path's
        self.assertProblem(*call(self.base, "PATCH", "/api/v1/transforms", raw=b"{}"), 501)
        self.assertProblem(*call(self.base, "POST", "/api/v1/transforms", raw=b"{}",
                                 content_type="text/plain"), 415)
        status, headers, body = call(self.base, "POST", "/api/v1/transforms",
                                     {"kind": "jacobi", "n": 3, "masses": [1, -1, 1]})
        self.assertProblem(status, headers, body, 422)
        self.assertEqual(body["errors"][0]["pointer"], "/masses/1")
        status, headers, body = call(self.base, "POST", "/api/v1/stabilizers",
                                     {"transform": {"kind": "matrix", "matrix": [[0, 1], [1, 0]]},
                                      "pairing": "given"})
        self.assertProblem(status, headers, body, 422)
        self.assertIn("trace", body["detail"])
        # too large a body (the server runs with --max-body 65536)
        big = json.dumps({"kind": "matrix", "matrix": [[1] * 100] * 100, "pad": "x" * 70000}).encode()
        self.assertProblem(*call(self.base, "POST", "/api/v1/transforms", raw=big), 413)
        # no Content-Length on a POST
        line, text = raw_exchange(self.server.port,
                                  b"POST /api/v1/transforms HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                                  b"Content-Type: application/json\r\n\r\n")
        self.assertIn(" 411 ", line, text)
        # too large a header (--max-header 4096)
        line, text = raw_exchange(self.server.port,
                                  b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Pad: " + b"y" * 8000 + b"\r\n\r\n")
        self.assertIn(" 431 ", line, text)
        line, text = raw_exchange(self.server.port, b"NOT HTTP AT ALL\r\n\r\n")
        self.assertIn(" 400 ", line, text)

    def test_json_input_is_strict_and_bounded(self):
        """Deep nesting is a 400 (and the process lives on), unknown keys a
        422 naming each, integers integers; nothing refused is stored."""
        deep = b'{"kind":"jacobi","n":3,"colour":' + b"[" * 30000 + b"]" * 30000 + b"}"
        sums = b'{"points":[0,1],"scale":' + b'{"kind":"sum","terms":[' * 2000 + b"1" + b"]}" * 2000 + b"}"
        for path, raw in (("/api/v1/transforms", deep), ("/api/v1/formations", sums)):
            status, headers, body = call(self.base, "POST", path, raw=raw)
            self.assertProblem(status, headers, body, 400)
            self.assertEqual(body["detail"], "the request body nests deeper than 64 levels")
        self.assertEqual(call(self.base, "GET", "/healthz")[0], 200)
        status, headers, body = call(self.base, "POST", "/api/v1/simulations", {
            "transform": {"kind": "jacobi", "n": 3},
            "formation": {"shape": {"kind": "regular_polygon", "n": 3, "colour": "red"}},
            "initial": {"random": {"seed": 1, "spread": 2}}, "steps": 10})
        self.assertProblem(status, headers, body, 422)
        self.assertEqual(body["type"], "urn:formation:problem:unknown-field")
        self.assertEqual([e["pointer"] for e in body["errors"]], ["/steps"])
        status, headers, body = call(self.base, "POST", "/api/v1/formations",
                                     {"shape": {"kind": "regular_polygon", "n": 3, "colour": "red",
                                                "size": 1}})
        self.assertEqual([e["pointer"] for e in body["errors"]], ["/shape/colour", "/shape/size"])
        for n in ("6.7", "true", "3e9"):
            status, headers, body = call(self.base, "POST", "/api/v1/transforms",
                                         raw=('{"kind":"jacobi","n":%s}' % n).encode())
            self.assertProblem(status, headers, body, 422)
            self.assertEqual(body["errors"][0]["pointer"], "/n", n)
        status, _, body = call(self.base, "POST", "/api/v1/transforms", raw=b'{"kind":"jacobi","n":6.0}')
        self.assertEqual((status, body["n"]), (201, 6))
        # a first row within the limit, then rows of another length
        status, headers, body = call(self.base, "POST", "/api/v1/transforms",
                                     raw=b'{"kind":"matrix","matrix":[[1,2,3]' + b",[]" * 20000 + b"]}")
        self.assertProblem(status, headers, body, 422)
        self.assertEqual(body["errors"][0]["pointer"], "/matrix")  # 20,001 rows > --max-agents
        status, headers, body = call(self.base, "POST", "/api/v1/transforms",
                                     raw=b'{"kind":"matrix","matrix":[[1,2,3]' + b",[]" * 500 + b"]}")
        self.assertProblem(status, headers, body, 422)
        self.assertEqual(body["errors"][0]["pointer"], "/matrix/1")

    def test_concurrent_writes_are_all_stored(self):
        import concurrent.futures
        def create(k):
            return call(self.base, "POST", "/api/v1/transforms",
                        {"kind": "jacobi", "n": 2 + k % 10, "name": "parallel-%d" % k})
        with concurrent.futures.ThreadPoolExecutor(max_workers=16) as pool:
            results = list(pool.map(create, range(64)))
        self.assertTrue(all(status == 201 for status, _, _ in results))
        ids = {body["id"] for _, _, body in results}
        self.assertEqual(len(ids), 64)
        for _, _, body in results[::8]:
            self.assertEqual(call(self.base, "GET", "/api/v1/transforms/" + body["id"])[2], body)

    def test_keep_alive_serves_many_requests_on_one_connection(self):
        conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=10)
        for _ in range(20):
            conn.request("GET", "/healthz")
            r = conn.getresponse()
            self.assertEqual(r.status, 200)
            r.read()
        conn.close()

    def test_metrics(self):
        call(self.base, "GET", "/healthz")
        status, headers, text = call(self.base, "GET", "/metrics")
        self.assertEqual(status, 200)
        self.assertTrue(headers["Content-Type"].startswith("text/plain"))
        self.assertIn('formation_http_requests_total{route="/healthz",status="200"}', text)
        self.assertIn("formation_http_request_duration_seconds_bucket", text)
        self.assertIn("formation_simulations_running 0", text)


class PlotAndFilesTest(unittest.TestCase):
    """GET …/plot.svg parsed by a real XML parser; the static files of
    --web-root over real HTTP (HEAD, 304, traversal as sent on the wire)."""

    @classmethod
    def setUpClass(cls):
        cls.data = tempfile.mkdtemp(prefix="formation-plot-")
        cls.web = os.path.join(cls.data, "web")
        os.makedirs(cls.web)
        with open(os.path.join(cls.web, "index.html"), "w") as f:
            f.write("<!doctype html><title>test page</title>")
        with open(os.path.join(cls.data, "outside.txt"), "w") as f:
            f.write("secret")
        cls.server = Server(SERVER, "--web-root", cls.web, data_dir=os.path.join(cls.data, "db"))
        cls.base = cls.server.base

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()
        shutil.rmtree(cls.data, ignore_errors=True)

    def test_plot_svg_is_valid_svg_of_the_stored_run(self):
        start = [[1.5 * i - 3.0, -4.0] for i in range(6)]
        status, _, run = call(self.base, "POST", "/api/v1/simulations", {
            "transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1.2, "avoidance_radius": 0.5},
            "initial": {"positions": start}, "duration": 4, "sample_interval": 0.1})
        self.assertEqual(status, 201, run)
        status, headers, text = call(self.base, "GET", "/api/v1/simulations/%s/plot.svg" % run["id"])
        self.assertEqual(status, 200)
        self.assertEqual(headers["Content-Type"], "image/svg+xml")
        root = ET.fromstring(text.encode())
        ns = "{http://www.w3.org/2000/svg}"
        self.assertEqual(root.tag, ns + "svg")
        paths = [e for e in root.iter(ns + "polyline") if "data-agent" in e.attrib]
        self.assertEqual(len(paths), 6)
        starts = sorted((int(e.get("data-agent")), float(e.get("cx")), float(e.get("cy")))
                        for e in root.iter(ns + "circle") if e.get("class") == "start")
        self.assertEqual([(i, x, y) for i, (x, y) in enumerate(start)], starts)
        ids = {e.get("id") for e in root.iter() if e.get("id")}
        self.assertTrue({"error", "min-distance", "r-line", "R-line", "desired"} <= ids, ids)
        self.assertProblem404(call(self.base, "GET", "/api/v1/simulations/si_missing/plot.svg"))

    def assertProblem404(self, answer):
        status, headers, body = answer
        self.assertEqual(status, 404)
        self.assertEqual(headers["Content-Type"], "application/problem+json")

    def test_files_head_and_revalidation(self):
        conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=30)
        conn.request("GET", "/")
        r = conn.getresponse()
        page = r.read()
        self.assertEqual((r.status, r.getheader("Content-Type")), (200, "text/html; charset=utf-8"))
        self.assertEqual(page, b"<!doctype html><title>test page</title>")
        etag = r.getheader("ETag")
        self.assertEqual(r.getheader("Cache-Control"), "no-cache")
        conn.request("HEAD", "/index.html")
        r = conn.getresponse()
        self.assertEqual((r.status, r.read()), (200, b""))
        self.assertEqual(int(r.getheader("Content-Length")), len(page))
        self.assertEqual(r.getheader("ETag"), etag)
        conn.request("GET", "/", headers={"If-None-Match": etag})
        r = conn.getresponse()
        self.assertEqual((r.status, r.read()), (304, b""))
        conn.request("HEAD", "/healthz")  # HEAD works wherever GET does
        r = conn.getresponse()
        self.assertEqual((r.status, r.read()), (200, b""))
        self.assertEqual(int(r.getheader("Content-Length")), len(b'{"status":"ok"}'))
        conn.close()
        for target in ("/../outside.txt", "/%2e%2e/outside.txt", "/..%2foutside.txt"):
            line, text = raw_exchange(self.server.port, (
                "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n" % target).encode())
            self.assertEqual(line, "HTTP/1.1 404 Not Found", target)
            self.assertNotIn("secret", text)


def hexagon_run(duration, sample_interval):
    return {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
            "duration": duration, "sample_interval": sample_interval}


def read_until_close(port, request_bytes):
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(request_bytes)
        chunks = []
        while True:
            chunk = s.recv(1 << 16)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)


class TrajectoryBodyTest(unittest.TestCase):
    """Trajectories are read from the store a chunk at a time and sent in
    pieces: chunked on HTTP/1.1, ended by the close on HTTP/1.0."""

    @classmethod
    def setUpClass(cls):
        # synchronous however slow the build (ASan): the runs answer 201
        cls.server = Server(SERVER, "--sync-budget-ms", "120000")
        cls.base = cls.server.base
        # 6 agents × 6,001 samples: three chunks of the store
        status, headers, run = call(cls.base, "POST", "/api/v1/simulations",
                                    hexagon_run(600, 0.1))
        assert status == 201, run
        cls.location = headers["Location"]

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_json_is_chunked_and_whole(self):
        conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=30)
        conn.request("GET", self.location + "/trajectory")
        r = conn.getresponse()
        self.assertEqual(r.status, 200)
        self.assertEqual(r.getheader("Transfer-Encoding"), "chunked")
        self.assertIsNone(r.getheader("Content-Length"))
        body = json.loads(r.read())
        self.assertEqual(len(body["t"]), 6001)
        self.assertEqual(sorted(body), ["error", "min_distance", "t", "xi", "z"])
        for column in ("z", "xi", "error", "min_distance"):
            self.assertEqual(len(body[column]), 6001, column)
        times = body["t"]
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])))
        self.assertAlmostEqual(times[-1], 600.0, places=9)
        # the connection stays usable after a chunked body
        conn.request("GET", "/healthz")
        self.assertEqual(conn.getresponse().status, 200)
        conn.close()

    def test_csv_has_a_line_per_sample_and_agent(self):
        status, headers, csv = call(self.base, "GET", self.location + "/trajectory?format=csv")
        self.assertEqual(status, 200)
        lines = csv.strip().split("\n")
        self.assertEqual(lines[0], "t,agent,x,y,xi_re,xi_im")
        self.assertEqual(len(lines), 1 + 6001 * 6)
        self.assertEqual(lines[-1].split(",")[:2], ["600.0", "5"])

    def test_head_has_the_header_alone(self):
        conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=30)
        conn.request("HEAD", self.location + "/trajectory")
        r = conn.getresponse()
        self.assertEqual(r.status, 200)
        self.assertEqual(r.read(), b"")
        conn.request("GET", "/healthz")  # nothing of a body came after the header
        self.assertEqual(conn.getresponse().status, 200)
        conn.close()

    def test_http_1_0_gets_the_body_ended_by_the_close(self):
        raw = read_until_close(self.server.port, (
            "GET %s/trajectory HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n" % self.location).encode())
        head, _, body = raw.partition(b"\r\n\r\n")
        self.assertTrue(head.startswith(b"HTTP/1.0 200"), head)
        self.assertNotIn(b"chunked", head.lower())
        self.assertEqual(len(json.loads(body)["t"]), 6001)


class StoreLimitTest(unittest.TestCase):
    """--max-stored-bytes: a write past it is a 507; how a run ends is still
    recorded; reads go on."""

    def test_a_full_store_refuses_writes_with_507(self):
        with Server(SERVER, "--max-stored-bytes", "400000", "--sync-budget-ms", "120000") as server:
            base = server.base
            # a trajectory of about 1.5 MB does not fit: the run is stored
            # failed, saying why, and has no trajectory (none of it is kept)
            status, headers, run = call(base, "POST", "/api/v1/simulations",
                                        hexagon_run(600, 0.1))
            self.assertEqual(status, 201, run)
            self.assertEqual(run["status"], "failed")
            self.assertIn("--max-stored-bytes", run["detail"])
            self.assertEqual(call(base, "GET", headers["Location"])[2], run)
            status, _, body = call(base, "GET", headers["Location"] + "/trajectory")
            self.assertEqual(status, 409, body)
            status, _, page = call(base, "GET", "/api/v1/transforms")
            self.assertEqual(status, 200, page)
            # formations fill what is left, then 507
            shape = {"points": [[i + 0.125, i - 0.375] for i in range(200)]}
            created, refused = 0, None
            for _ in range(400):
                status, _, body = call(base, "POST", "/api/v1/formations", shape)
                if status != 201:
                    refused = (status, body)
                    break
                created += 1
            self.assertGreater(created, 10)
            self.assertIsNotNone(refused, "the store never filled")
            self.assertEqual(refused[0], 507, refused[1])
            self.assertEqual(refused[1]["type"], "urn:formation:problem:storage-full")
            self.assertEqual(call(base, "GET", "/healthz")[0], 200)


class BackgroundSimulationTest(unittest.TestCase):
    """--sync-budget-ms 0: runs answer 202; progress, completion, cancel."""

    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, "--sync-budget-ms", "0")
        cls.base = cls.server.base

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def run_body(self, duration):
        return {"transform": {"kind": "paper_hexagon"},
                "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
                "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
                "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
                "duration": duration, "sample_interval": 1}

    def test_progress_then_completed(self):
        status, headers, body = call(self.base, "POST", "/api/v1/simulations", self.run_body(400))
        self.assertEqual(status, 202, body)
        location = headers["Location"]
        seen = []
        for _ in range(3000):
            _, _, doc = call(self.base, "GET", location)
            if doc["status"] != "running":
                break
            seen.append(doc["progress"])
            time.sleep(0.005)
        self.assertEqual(doc["status"], "completed", doc)
        self.assertEqual(seen, sorted(seen))  # progress only grows
        _, _, metrics = call(self.base, "GET", "/metrics")
        self.assertIn("formation_simulations_running 0", metrics)

    def test_concurrent_limit_is_503_with_retry_after(self):
        locations = []
        for _ in range(4):  # the default --max-simulations
            status, headers, body = call(self.base, "POST", "/api/v1/simulations", self.run_body(100000))
            self.assertEqual(status, 202, body)
            locations.append(headers["Location"])
        status, headers, body = call(self.base, "POST", "/api/v1/simulations", self.run_body(10))
        self.assertEqual(status, 503, body)
        self.assertEqual(headers["Retry-After"], "1")
        for location in locations:
            self.assertEqual(call(self.base, "DELETE", location)[2]["status"], "cancelled")

    def test_cancel(self):
        status, headers, body = call(self.base, "POST", "/api/v1/simulations", self.run_body(100000))
        self.assertEqual(status, 202, body)
        _, _, metrics = call(self.base, "GET", "/metrics")
        self.assertIn("formation_simulations_running 1", metrics)
        status, _, doc = call(self.base, "DELETE", headers["Location"])
        self.assertEqual((status, doc["status"]), (200, "cancelled"))
        self.assertLess(doc["progress"], 1.0)


class TimeoutTest(unittest.TestCase):
    """--idle-timeout and --read-timeout close connections that stall."""

    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, "--idle-timeout", "1", "--read-timeout", "1")

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def closed_after(self, sock):
        """Seconds until the server closes the connection (recv returns b'')."""
        start = time.monotonic()
        sock.settimeout(10)
        while sock.recv(4096):
            pass
        return time.monotonic() - start

    def test_idle_connection_is_closed(self):
        with socket.create_connection(("127.0.0.1", self.server.port)) as s:
            elapsed = self.closed_after(s)
        self.assertGreater(elapsed, 0.5)
        self.assertLess(elapsed, 5.0)

    def test_stalled_body_is_closed(self):
        with socket.create_connection(("127.0.0.1", self.server.port)) as s:
            s.sendall(b"POST /api/v1/transforms HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                      b"Content-Type: application/json\r\nContent-Length: 40\r\n\r\n{\"ki")
            elapsed = self.closed_after(s)
        self.assertLess(elapsed, 5.0)
        # the server is still well
        self.assertEqual(call(self.server.base, "GET", "/healthz")[0], 200)


class RestartTest(unittest.TestCase):
    def test_restart_keeps_the_data_and_sigterm_exits_0(self):
        data = tempfile.mkdtemp(prefix="formation-restart-")
        try:
            first = Server(SERVER, data_dir=data)
            _, _, t = call(first.base, "POST", "/api/v1/transforms", {"kind": "jacobi", "n": 5})
            _, _, s = call(first.base, "POST", "/api/v1/stabilizers", {"transform_id": t["id"]})
            code, log = first.stop()
            self.assertEqual(code, 0, log)
            self.assertIn("POST /api/v1/transforms 201", log)  # the access log
            self.assertTrue(os.path.exists(os.path.join(data, "formation.sqlite")))
            second = Server(SERVER, data_dir=data)
            self.assertEqual(call(second.base, "GET", "/api/v1/transforms/" + t["id"])[2], t)
            self.assertEqual(call(second.base, "GET", "/api/v1/stabilizers/" + s["id"])[2], s)
            self.assertEqual(second.stop()[0], 0)
        finally:
            shutil.rmtree(data, ignore_errors=True)

    def test_sigterm_lets_an_in_flight_request_finish(self):
        data = tempfile.mkdtemp(prefix="formation-drain-")
        try:
            # the budget and the grace are raised so a slow (sanitizer) build
            # still answers synchronously: the test is about draining, not
            # about either limit
            server = Server(SERVER, "--sync-budget-ms", "60000", "--shutdown-grace", "300",
                            data_dir=data)
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=90)
            # a request that takes a while: n = 300 (the stabilizer alone takes
            # about a second in Release), then a short simulation with avoidance
            n = 300
            body = json.dumps({
                "transform": {"kind": "jacobi", "n": n, "order": [n - 1] + list(range(n - 1))},
                "formation": {"shape": {"kind": "regular_polygon", "n": n, "side": 1.5}},
                "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
                "initial": {"random": {"seed": 2, "radius": 20}},
                "duration": 0.5, "sample_interval": 0.25, "tolerance": 1e-6})
            conn.request("POST", "/api/v1/simulations", body, {"Content-Type": "application/json"})
            time.sleep(0.3)
            server.proc.send_signal(signal.SIGTERM)
            r = conn.getresponse()
            self.assertEqual(r.status, 201)
            self.assertEqual(json.loads(r.read())["status"], "completed")
            conn.close()
            code, log = server.wait()  # SIGTERM was sent above
            self.assertEqual(code, 0, log)
            # the signal came while the request was being computed
            self.assertLess(log.index("signal 15: stopping"),
                            log.index("POST /api/v1/simulations 201"), log)
        finally:
            shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
