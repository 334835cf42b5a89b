import asyncio, json, sys, time, urllib.request, websockets
async def main(port):
    body = json.dumps({"transform": {"kind": "paper_hexagon"},
        "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
        "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
        "duration": 4, "sample_interval": 0.1}).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}/api/v1/simulations", data=body, method="POST")
    req.add_header("Content-Type", "application/json")
    run = json.loads(urllib.request.urlopen(req).read())
    start = time.monotonic()
    async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/simulations/{run['id']}/stream?speed=4") as ws:
        ts = []
        while True:
            m = json.loads(await ws.recv())
            if m["type"] != "frame": print("end:", m); break
            ts.append(m["t"])
    print("frames", len(ts), "t", ts[0], "..", ts[-1], "wall %.2f s (expect about 1)" % (time.monotonic() - start))
    async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/simulations/si_missing/stream") as ws:
        print(json.loads(await ws.recv())["problem"]["status"])
        try:
            await ws.recv()
        except websockets.ConnectionClosed as e:
            print("closed with", e.code)
asyncio.run(main(int(sys.argv[1])))
