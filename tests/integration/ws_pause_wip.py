import asyncio, json, sys, time, websockets
async def main(port):
    async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/stream") as ws:
        await ws.send(json.dumps({"type": "start", "speed": 2, "simulation": {
            "transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
            "duration": 4, "sample_interval": 0.1}}))
        start = time.monotonic(); n = 0; paused_seen = 0
        while True:
            m = json.loads(await ws.recv())
            if m["type"] != "frame": break
            n += 1
            if n == 5:
                await ws.send(json.dumps({"type": "pause"}))
                try:
                    while True:
                        await asyncio.wait_for(ws.recv(), 0.6); paused_seen += 1
                except asyncio.TimeoutError:
                    pass
                await ws.send(json.dumps({"type": "resume"}))
        print("frames", n, "frames while paused (after the first 0.6 s window)", paused_seen, "wall %.2f s" % (time.monotonic() - start))
asyncio.run(main(int(sys.argv[1])))
