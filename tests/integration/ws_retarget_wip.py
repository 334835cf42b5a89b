import asyncio, json, sys, websockets
async def main(port):
    async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/stream") as ws:
        await ws.send(json.dumps({"type": "start", "speed": 20, "simulation": {
            "transform": {"kind": "jacobi", "n": 6},
            "formation": {"shape": {"kind": "regular_polygon", "n": 6, "side": 2}},
            "initial": {"random": {"seed": 1, "radius": 4}},
            "duration": 30, "sample_interval": 0.5}}))
        ts, errs = [], []; sent = False
        while True:
            m = json.loads(await ws.recv())
            if m["type"] != "frame": print("end:", m["type"]); break
            ts.append(m["t"]); errs.append(m["error"])
            if m["t"] >= 15 and not sent:
                await ws.send(json.dumps({"type": "retarget", "formation": {"shape": {"kind": "regular_polygon", "n": 6, "side": 6}}}))
                sent = True
        assert all(b > a for a, b in zip(ts, ts[1:])), "t not increasing"
        k = next(i for i, t in enumerate(ts) if t > 15)
        print("frames", len(ts), "error before retarget %.3g, just after %.3g, at the end %.3g" % (errs[k - 1], max(errs[k:k + 3]), errs[-1]))
asyncio.run(main(int(sys.argv[1])))
