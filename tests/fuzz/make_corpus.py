#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/).

The request bodies and messages are those of the tests (tests/integration/
test_server.py, test_stream.py, tests/api/*_test.cpp), written as the bytes
each target reads: fuzz_json takes a digit that picks the conversion
(fuzz_json.cpp) followed by the JSON text, fuzz_http the bytes of an HTTP/1.1
connection ("$id" stands for the id of the last resource created). Files are
named by the SHA-1 of their content, as libFuzzer names what it adds.
Run it again after changing the seeds; it removes the files it no longer
writes.
"""
import hashlib
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))

LINE_START = [[1.5 * i - 3.0, -4.0] for i in range(6)]
HEXAGON = {"shape": {"kind": "paper_hexagon", "side": 2}}
AVOIDANCE = {"detection_radius": 1, "avoidance_radius": 0.4}
SCALE_SUM = {"kind": "sum", "terms": [1, {"kind": "sine", "amplitude": 0.5, "omega": 2}]}

TRANSFORMS = [
    {"kind": "jacobi", "n": 6, "masses": [1, 2, 3, 4, 5, 6]},
    {"kind": "paper_hexagon"},
    {"kind": "jacobi", "n": 5},
    {"kind": "matrix", "matrix": [[1, 0], [1, -1]], "name": "two"},
    {"kind": "matrix", "matrix": [[[1, 0], [0, 1]], [[0, -1], 2]]},
]
FORMATIONS = [
    HEXAGON,
    {"shape": {"kind": "regular_polygon", "n": 6, "side": 2}},
    {"points": [[0, 0], [1, 0], [0, 1]], "scale": SCALE_SUM,
     "rotation": {"kind": "linear", "offset": 0, "rate": 0.1},
     "centroid": {"x": {"kind": "sine", "offset": 1, "amplitude": 3, "omega": 2, "phase": 0.5},
                  "y": 0}},
]
TIME_FUNCTIONS = [
    {"kind": "sum", "terms": [2, {"kind": "sine", "offset": 1, "amplitude": 3, "omega": 2,
                                  "phase": 0.5}, {"kind": "linear", "offset": 0, "rate": -1}]},
    {"kind": "linear", "offset": 1, "rate": 2},
]
SIMULATIONS = [
    {"transform": {"kind": "paper_hexagon"}, "formation": HEXAGON, "avoidance": AVOIDANCE,
     "initial": {"positions": LINE_START}, "domain": "z", "duration": 20,
     "sample_interval": 0.5, "tolerance": 1e-10},
    {"transform": {"kind": "paper_hexagon"}, "formation": HEXAGON, "avoidance": AVOIDANCE,
     "initial": {"positions": LINE_START}, "duration": 2, "sample_interval": 1,
     "domain": "xi"},
    {"transform": {"kind": "paper_hexagon"}, "formation": HEXAGON, "dynamics": "double",
     "gamma": 5, "initial": {"positions": LINE_START}, "duration": 2, "sample_interval": 1},
]
STREAM_MESSAGES = [
    {"type": "start", "simulation": SIMULATIONS[1], "speed": 4, "fps": "max", "desired": True},
    {"type": "pause"}, {"type": "resume"}, {"type": "stop"},
    {"type": "speed", "speed": 4}, {"type": "speed", "speed": "max"},
    {"type": "retarget", "formation": {"shape": {"kind": "regular_polygon", "n": 6, "side": 3}}},
]


def compact(value):
    return json.dumps(value, separators=(",", ":"))


def json_seeds():
    yield "0" + compact({"a": [1, 2.5, "x", None, True, {"b": {}}]})
    for t in TRANSFORMS:
        yield "1" + compact(t)
    for f in FORMATIONS:
        yield "2" + compact(f)
    for f in TIME_FUNCTIONS:
        yield "3" + compact(f)
    for s in SIMULATIONS:
        yield "4" + compact(s)
    for m in STREAM_MESSAGES:
        yield "5" + compact(m)


def http(method, target, body=None, headers=()):
    lines = ["%s %s HTTP/1.1" % (method, target), "Host: 127.0.0.1"]
    lines += list(headers)
    data = b""
    if body is not None:
        data = (body if isinstance(body, str) else compact(body)).encode()
        lines += ["Content-Type: application/json", "Content-Length: %d" % len(data)]
    return ("\r\n".join(lines) + "\r\n\r\n").encode() + data


def http_seeds():
    for target in ["/healthz", "/metrics", "/api/v1/openapi.json", "/", "/index.html",
                   "/api/v1/transforms?limit=2", "/api/v1/simulations?limit=1&after=x",
                   "/api/v1/nothing", "/../secret.txt", "/%2e%2e/web-private/secret.txt"]:
        yield http("GET", target)
    yield http("HEAD", "/app.js")
    yield http("GET", "/", headers=['If-None-Match: "x"'])
    yield http("PATCH", "/api/v1/transforms", "{}")
    yield http("POST", "/api/v1/transforms", '{"kind":')
    for t in TRANSFORMS[:3]:  # created, then read, listed and deleted
        yield (http("POST", "/api/v1/transforms", t) + http("GET", "/api/v1/transforms/$id")
               + http("GET", "/api/v1/transforms?limit=1") + http("DELETE", "/api/v1/transforms/$id"))
    yield (http("POST", "/api/v1/transforms", {"kind": "paper_hexagon"})
           + http("POST", "/api/v1/stabilizers", {"transform_id": "$id", "rate": 1})
           + http("GET", "/api/v1/stabilizers/$id"))
    yield http("POST", "/api/v1/stabilizers/verify",
               {"transform": {"kind": "paper_hexagon"}, "d": [1, 1, 1, 1, 1, 1]})
    yield http("POST", "/api/v1/stabilizers",
               {"transform": {"kind": "paper_hexagon"}, "dynamics": "double", "gamma": 5.0})
    for f in FORMATIONS:
        yield http("POST", "/api/v1/formations", f) + http("GET", "/api/v1/formations/$id")
    for s in SIMULATIONS:
        yield (http("POST", "/api/v1/simulations", s) + http("GET", "/api/v1/simulations/$id")
               + http("GET", "/api/v1/simulations/$id/trajectory?format=csv")
               + http("GET", "/api/v1/simulations/$id/plot.svg"))
    yield http("POST", "/api/v1/potential",
               {"transform": {"kind": "paper_hexagon"}, "positions": LINE_START,
                "avoidance": {"detection_radius": 2, "avoidance_radius": 0.4}})
    body = compact({"kind": "jacobi", "n": 4}).encode()
    yield (b"POST /api/v1/transforms HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
           b"Transfer-Encoding: chunked\r\n\r\n%x\r\n%s\r\n0\r\n\r\n" % (len(body), body))


def write(target, seeds):
    folder = os.path.join(HERE, "corpus", target)
    os.makedirs(folder, exist_ok=True)
    wanted = set()
    for seed in seeds:
        data = seed if isinstance(seed, bytes) else seed.encode()
        name = hashlib.sha1(data).hexdigest()
        wanted.add(name)
        with open(os.path.join(folder, name), "wb") as f:
            f.write(data)
    for name in os.listdir(folder):
        if name not in wanted:
            os.remove(os.path.join(folder, name))
    print("%s: %d files" % (folder, len(wanted)))


if __name__ == "__main__":
    write("fuzz_json", json_seeds())
    write("fuzz_http", http_seeds())
