#!/usr/bin/python3
"""Integration test of the browser viewer (clients/web) served by
formation-server at /: the static serving checked with raw HTTP requests
(content types, caching headers, every module the page imports, traversal
refused), then the page itself in Debian's Chromium driven by the npm package
playwright-core (web/viewer_test.mjs, run beside the node_modules that
FORMATION_NODE_MODULES names, which ctest's fixture npm_tools installs:
npm_tools.py):
analysis, stabilizer and eigenvalue plot, a live stream drawn on the canvas,
pause/resume, retarget, speed, stop, and server errors next to their fields;
the stream's frames, taken off the wire, checked against what the page drew
(their "desired" positions and "segment") and against their own "error".
Standard library only. Run: test_web_viewer.py PATH/TO/formation-server
Env: VIEWER_SCREENSHOT=PATH saves the mid-stream screenshot there (default:
viewer.png in the current directory); CHROMIUM overrides /usr/bin/chromium;
VIEWER_WEB_ROOT serves another copy of the page (e.g. a broken one, to see the
test fail) instead of clients/web."""
import http.client
import json
import os
import re
import subprocess
import sys
import unittest

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402
from npm_tools import NodeScript  # noqa: E402

SERVER = None  # path to the binary, from argv
TOKEN = "viewer-test-token-0123456789"  # the server is started with it
HERE = os.path.dirname(os.path.abspath(__file__))
WEB_ROOT = os.path.abspath(os.environ.get("VIEWER_WEB_ROOT")
                           or os.path.join(HERE, "..", "..", "clients", "web"))
SCRIPT = os.path.join(HERE, "web", "viewer_test.mjs")
# playwright-core 1.66 (package.json) drives Chromium 156 (Debian 12's) over CDP.
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


def raw_get(port, target, headers=None):
    """(status, headers dict with lower-case names, body bytes) of GET target, sent as is."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.putrequest("GET", target, skip_accept_encoding=True)  # target not normalised
        for k, v in (headers or {}).items():
            conn.putheader(k, v)
        conn.endheaders()
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()


class WebViewerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # With a token: the viewer's own files need none, everything it asks
        # of the API (REST and its stream) carries the one given in its address.
        cls.server = Server(SERVER, "--web-root", WEB_ROOT, token=TOKEN)
        cls.port = cls.server.port

    @classmethod
    def tearDownClass(cls):
        code, log = cls.server.stop()
        assert code == 0, log

    def test_static_files_with_their_types_and_caching(self):
        for target, media_type in (("/", "text/html"), ("/index.html", "text/html"),
                                   ("/main.js", "text/javascript"), ("/style.css", "text/css"),
                                   ("/favicon.svg", "image/svg+xml")):
            status, headers, body = raw_get(self.port, target)
            self.assertEqual(status, 200, target)
            self.assertEqual(headers["content-type"].split(";")[0].strip(), media_type, target)
            self.assertIn("etag", headers, target)
            self.assertIn("cache-control", headers, target)
            name = "index.html" if target == "/" else target[1:]
            with open(os.path.join(WEB_ROOT, name), "rb") as f:
                self.assertEqual(body, f.read(), target)
            again, _, _ = raw_get(self.port, target, {"If-None-Match": headers["etag"]})
            self.assertEqual(again, 304, target)

    def test_every_module_the_page_loads_is_served(self):
        """index.html's script and stylesheet, and every ES module imported from there on."""
        _, _, page = raw_get(self.port, "/")
        html = page.decode()
        todo = re.findall(r'<script[^>]+src="([^"]+)"', html) + re.findall(r'<link[^>]+href="([^"]+)"', html)
        self.assertIn("main.js", todo)
        seen = set()
        while todo:
            name = todo.pop()
            if name in seen:
                continue
            seen.add(name)
            self.assertFalse(re.match(r"^[a-z]+:|^//", name), "loaded from elsewhere: " + name)
            status, headers, body = raw_get(self.port, "/" + name.lstrip("./"))
            self.assertEqual(status, 200, name)
            if name.endswith(".js"):
                self.assertTrue(headers["content-type"].startswith("text/javascript"), (name, headers))
                todo += [m.lstrip("./") for m in re.findall(r'from\s+"(\./[^"]+)"', body.decode())]
        self.assertGreaterEqual(len([s for s in seen if s.endswith(".js")]), 8, seen)

    def test_nothing_outside_the_root(self):
        for target in ("/../CMakeLists.txt", "/../../CMakeLists.txt", "/%2e%2e/CMakeLists.txt",
                       "/%2e%2e/%2e%2e/CMakeLists.txt", "/%2E%2E%2FREADME.md", "/..%2f..%2fREADME.md",
                       "/./../README.md", "/%2e%2e/", "/nope.js", "/README.md/../../../CMakeLists.txt"):
            status, _, body = raw_get(self.port, target)
            self.assertEqual(status, 404, target)
            self.assertNotIn(b"cmake_minimum_required", body, target)
            self.assertNotIn(b"# formation server", body, target)

    def test_the_api_is_still_the_api(self):
        status, headers, body = raw_get(self.port, "/healthz")
        self.assertEqual((status, json.loads(body)), (200, {"status": "ok"}))

    def test_the_api_needs_the_token_the_files_do_not(self):
        status, headers, body = raw_get(self.port, "/api/v1/openapi.json")
        self.assertEqual(status, 401, body)
        self.assertIn("bearer", headers["www-authenticate"].lower())
        status, _, _ = raw_get(self.port, "/api/v1/openapi.json", self.server.auth())
        self.assertEqual(status, 200)
        status, _, _ = raw_get(self.port, "/main.js")
        self.assertEqual(status, 200)

    def test_viewer_in_chromium(self):
        if not os.path.exists(CHROMIUM):
            self.skipTest("%s is missing: apt-get install chromium (CI installs it)" % CHROMIUM)
        # ESM imports resolve from the script's directory: it runs from a copy
        # beside the fixture's node_modules.
        with NodeScript(SCRIPT) as script:
            env = dict(os.environ, CHROMIUM=CHROMIUM, VIEWER_TOKEN=TOKEN,
                       VIEWER_SCREENSHOT=os.path.abspath(os.environ.get("VIEWER_SCREENSHOT", "viewer.png")))
            done = subprocess.run(script.command(self.server.base), capture_output=True, text=True,
                                  timeout=180, env=env)
        lines = done.stdout.strip().splitlines()
        seen = json.loads(lines[-1]) if lines else {}
        self.assertEqual(done.returncode, 0, "%s\n%s\n%s" % (seen.get("failure"), done.stdout, done.stderr))
        self.assertGreaterEqual(len(seen["checks"]), 30, seen["checks"])
        self.assertTrue(os.path.getsize(seen["screenshot"]) > 10000, seen["screenshot"])
        print("\n  %d checks passed; frames %s; screenshot %s"
              % (len(seen["checks"]), seen["frames"], seen["screenshot"]), file=sys.stderr)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
