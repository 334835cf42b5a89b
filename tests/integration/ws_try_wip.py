import asyncio, json, sys, websockets
async def main(port):
    async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/stream") as ws:
        await ws.send(json.dumps({"type": "start", "fps": 30, "speed": "max", "simulation": {
            "transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
            "duration": 5, "sample_interval": 0.1}}))
        frames = 0; last_t = -1; last = None
        while True:
            m = json.loads(await ws.recv())
            if m["type"] == "frame":
                assert m["t"] > last_t; last_t = m["t"]; frames += 1
            else:
                last = m; break
        print("frames", frames, "last t", last_t, "then", last["type"], last.get("summary", {}).get("final_error"))
        await ws.send("not json")
        print(json.loads(await ws.recv())["problem"]["status"])
asyncio.run(main(int(sys.argv[1])))
