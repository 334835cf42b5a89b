"""REST client of formation-server (api/openapi.json), standard library only.

Every method returns the server's JSON document as a plain dict (complex
numbers stay ``[re, im]`` pairs, see ``to_complex``) and raises
``FormationError`` for a problem answer or a transport failure, so a script
has one thing to catch.
"""
from __future__ import annotations

import http.client
import json
import time
import urllib.error
import urllib.parse
import urllib.request

from .errors import FormationError


class Client:
    """One formation-server, by base URL. Cheap to create; holds no socket.

    timeout is per HTTP request (connect and each read), in seconds; the
    polling of a long simulation is many requests and has no overall limit.
    token is the server's bearer token (--auth-token-file), sent with every
    request and stream; None when the server needs none.
    """

    def __init__(self, base_url="http://127.0.0.1:8080", timeout=60.0, token=None):
        self.base_url = base_url.rstrip("/")
        self.timeout = timeout
        self.token = token

    # -- service --------------------------------------------------------
    def health(self) -> dict:
        """GET /healthz: {"status": "ok"} when the server is up."""
        return self._request("GET", "/healthz")[1]

    # -- transforms, stabilizers, formations ------------------------------
    def create_transform(self, body: dict) -> dict:
        """POST /api/v1/transforms: the stored transform and its analysis."""
        return self._request("POST", "/api/v1/transforms", body)[1]

    def transform(self, id) -> dict:
        """GET /api/v1/transforms/{id}."""
        return self._request("GET", "/api/v1/transforms/" + _segment(id))[1]

    def stabilize(self, body: dict) -> dict:
        """POST /api/v1/stabilizers: a diagonal D and its verification.

        When no stabilizer exists or none is found, the FormationError has
        ``no_stabilizer`` set (problem types proved-impossible,
        stabilizer-not-found, gamma-too-small) and the reason in ``detail``.
        """
        return self._request("POST", "/api/v1/stabilizers", body)[1]

    def verify(self, body: dict) -> dict:
        """POST /api/v1/stabilizers/verify: the verdict on the caller's D."""
        return self._request("POST", "/api/v1/stabilizers/verify", body)[1]

    def stabilizer(self, id) -> dict:
        """GET /api/v1/stabilizers/{id}."""
        return self._request("GET", "/api/v1/stabilizers/" + _segment(id))[1]

    def gain(self, id) -> dict:
        """GET /api/v1/stabilizers/{id}/gain: K_z = inv(Phi) D P and
        K_xi = D P inv(Phi) (gain_z, gain_xi; position_ and velocity_ ones
        for a double integrator)."""
        return self._request("GET", "/api/v1/stabilizers/%s/gain" % _segment(id))[1]

    def transient(self, id, horizon=None, points=None) -> dict:
        """GET /api/v1/stabilizers/{id}/transient: ||e^{Ft}|| over a grid
        (times, norms, grid_peak); the server's defaults unless given."""
        query = {k: v for k, v in (("horizon", horizon), ("points", points)) if v is not None}
        path = "/api/v1/stabilizers/%s/transient" % _segment(id)
        return self._request("GET", path + ("?" + urllib.parse.urlencode(query) if query else ""))[1]

    def transient_svg(self, id, compare=(), horizon=None, points=None) -> str:
        """GET /api/v1/stabilizers/{id}/transient.svg: the curve of id and of
        up to seven stabilizers in ``compare`` drawn on one grid, as SVG text."""
        query = {k: v for k, v in (("horizon", horizon), ("points", points)) if v is not None}
        if compare:
            query["compare"] = ",".join(compare)
        path = "/api/v1/stabilizers/%s/transient.svg" % _segment(id)
        return self._request("GET", path + ("?" + urllib.parse.urlencode(query) if query else ""))[1]

    def create_formation(self, body: dict) -> dict:
        """POST /api/v1/formations."""
        return self._request("POST", "/api/v1/formations", body)[1]

    # -- simulations ------------------------------------------------------
    def simulate(self, body: dict, wait=True, poll_interval=0.2, progress=None) -> dict:
        """POST /api/v1/simulations and, by default, the finished document.

        The server answers 201 with the finished run, or 202 {id, status:
        "running", progress} when the run outlasts its --sync-budget-ms. With
        wait=True a 202 is followed by polling (see ``wait_for``), calling
        progress(fraction) on the way; with wait=False the 202 document is
        returned as it is. The finished document is returned whatever its
        status (completed, diverged, cancelled, failed...): check "status".
        """
        status, doc = self._request("POST", "/api/v1/simulations", body)
        if status == 202 and wait:
            return self.wait_for(doc["id"], poll_interval, progress, first=doc)
        return doc

    def wait_for(self, id, poll_interval=0.2, progress=None, first=None) -> dict:
        """Polls GET /api/v1/simulations/{id} until its status is no longer
        "running"; returns that document. progress(fraction), if given, is
        called with every fraction seen (the server's, in [0, 1], never
        decreasing), the last one the finished document's. ``first`` is a
        document already fetched (the 202 answer), reported before polling.
        """
        doc = first if first is not None else self.simulation(id)
        while True:
            if progress is not None and "progress" in doc:
                progress(doc["progress"])
            if doc.get("status") != "running":
                return doc
            time.sleep(poll_interval)
            doc = self.simulation(id)

    def simulation(self, id) -> dict:
        """GET /api/v1/simulations/{id}: status, progress, summary, request."""
        return self._request("GET", "/api/v1/simulations/" + _segment(id))[1]

    def cancel(self, id) -> dict:
        """DELETE /api/v1/simulations/{id}.

        A running simulation is cancelled and its final document (status
        "cancelled") returned; a finished one is deleted (204) and {} is
        returned.
        """
        return self._request("DELETE", "/api/v1/simulations/" + _segment(id))[1]

    def trajectory(self, id) -> dict:
        """GET /api/v1/simulations/{id}/trajectory: t, z, xi, error... (409
        while the run is still going)."""
        return self._request("GET", "/api/v1/simulations/%s/trajectory" % _segment(id))[1]

    def plot_svg(self, id) -> str:
        """GET /api/v1/simulations/{id}/plot.svg: the run drawn as SVG text."""
        return self._request("GET", "/api/v1/simulations/%s/plot.svg" % _segment(id))[1]

    # -- sweeps -----------------------------------------------------------
    def start_sweep(self, body: dict) -> dict:
        """POST /api/v1/sweeps: {"simulation": <a simulate() body>, "grid":
        {"/json/pointer": [values...]}} or {"simulation": ..., "count": N,
        "seed": s}. Returns the 202 document {id, status: "running", runs};
        the runs are computed by the servers' sweep workers."""
        return self._request("POST", "/api/v1/sweeps", body)[1]

    def sweep(self, id) -> dict:
        """GET /api/v1/sweeps/{id}: status, counts, progress and the
        aggregate of the runs recorded so far."""
        return self._request("GET", "/api/v1/sweeps/" + _segment(id))[1]

    def wait_for_sweep(self, id, poll_interval=0.5, progress=None) -> dict:
        """Polls the sweep until its status is no longer "running"; returns
        that document. progress(fraction) is called with each fraction seen."""
        while True:
            doc = self.sweep(id)
            if progress is not None:
                progress(doc["progress"])
            if doc.get("status") != "running":
                return doc
            time.sleep(poll_interval)

    def sweep_runs(self, id, page_size=500):
        """Every recorded run of the sweep, by index (a generator over the
        pages of GET /api/v1/sweeps/{id}/runs)."""
        path = "/api/v1/sweeps/%s/runs?limit=%d" % (_segment(id), page_size)
        while path:
            page = self._request("GET", path)[1]
            yield from page["items"]
            path = page.get("next")

    def sweep_runs_csv(self, id) -> str:
        """GET /api/v1/sweeps/{id}/runs?format=csv: every recorded run."""
        return self._request("GET", "/api/v1/sweeps/%s/runs?format=csv" % _segment(id))[1]

    def cancel_sweep(self, id) -> dict:
        """DELETE /api/v1/sweeps/{id}: a sweep with runs to go is cancelled
        (its document returned); a finished one is deleted ({})."""
        return self._request("DELETE", "/api/v1/sweeps/" + _segment(id))[1]

    # -- streams ----------------------------------------------------------
    def stream(self, body: dict, fps=30, speed=1, desired=False):
        """A live run of a POST /api/v1/simulations body over /api/v1/stream.

        Returns a connected ``Stream`` (iterate it for frames). fps and speed
        are numbers or "max" (docs/streaming.md). desired=True adds z_d(t),
        the positions being tracked, to every frame as "desired".
        """
        from .stream import Stream  # websockets is needed for streams only
        start = {"type": "start", "simulation": body, "fps": fps, "speed": speed,
                 "desired": bool(desired)}
        return Stream(self._ws_url("/api/v1/stream"), start=start, timeout=self.timeout,
                      headers=self._auth())

    def replay(self, id, fps=30, speed=1, desired=False):
        """A stored run replayed over /api/v1/simulations/{id}/stream."""
        from .stream import Stream
        query = urllib.parse.urlencode({"fps": fps, "speed": speed,
                                        "desired": "true" if desired else "false"})
        path = "/api/v1/simulations/%s/stream?%s" % (_segment(id), query)
        return Stream(self._ws_url(path), start=None, timeout=self.timeout,
                      headers=self._auth())

    # -- transport --------------------------------------------------------
    def _auth(self) -> dict:
        return {"Authorization": "Bearer " + self.token} if self.token else {}

    def _ws_url(self, path: str) -> str:
        scheme, rest = self.base_url.split("://", 1)
        return {"http": "ws", "https": "wss"}.get(scheme, scheme) + "://" + rest + path

    def _request(self, method: str, path: str, body=None):
        """(status, parsed body): JSON as a dict, other text as str, an empty
        body as {}. A 4xx/5xx answer or a failed exchange raises."""
        url = self.base_url + path
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(url, data=data, method=method, headers=self._auth())
        if data is not None:
            request.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                return response.status, _parse(response, response.read())
        except urllib.error.HTTPError as answer:
            raise _problem(answer) from None
        except urllib.error.URLError as failure:
            raise FormationError.unreachable(url, failure.reason) from None
        except (OSError, http.client.HTTPException) as failure:  # reset, timeout mid-exchange
            raise FormationError.unreachable(url, str(failure) or type(failure).__name__) from None


def _segment(id) -> str:
    """An id as one URL path segment (ids are server-made, but a script may
    pass anything: it must not walk to another route)."""
    return urllib.parse.quote(str(id), safe="")


def _parse(response, raw: bytes):
    if not raw:
        return {}
    text = raw.decode("utf-8", errors="replace")
    if "json" not in response.headers.get("Content-Type", ""):
        return text
    try:
        return json.loads(text)
    except ValueError:
        raise FormationError(response.status, title="malformed JSON from the server",
                             detail=text[:200]) from None


def _problem(answer: urllib.error.HTTPError) -> FormationError:
    """The FormationError of a 4xx/5xx: its problem+json body if it has one."""
    try:
        raw = answer.read()
    except OSError:
        raw = b""
    text = raw.decode("utf-8", errors="replace")
    problem = {}
    if "json" in (answer.headers.get("Content-Type", "") if answer.headers else ""):
        try:
            parsed = json.loads(text)
            problem = parsed if isinstance(parsed, dict) else {}
        except ValueError:
            pass
    return FormationError(answer.code, problem, title=answer.reason or "HTTP error",
                          detail="" if problem else text.strip()[:200])
