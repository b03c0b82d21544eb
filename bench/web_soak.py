"""A keepalive soak of the live view's feed: one hilsim run --web session
for SECONDS (default 300) of real time with no ECU, and one
python3-websockets reader that pings every 0.5 s (its default is 20 s;
an unanswered ping closes the connection with 1011). It prints how long the
reader stayed connected, the batches and PONGs it got, and the last PONG
latency; exit 0 when it was connected to the end.

usage: /usr/bin/python3 bench/web_soak.py BUILD [SECONDS]
"""

import asyncio
import os
import re
import subprocess
import sys
import tempfile
import time

import websockets


async def read(url, seconds, out):
    t0 = time.monotonic()
    out.update(batches=0, pongs=0, latency=0.0, closed=None)
    try:
        async with websockets.connect(url, max_size=None, ping_interval=0.5,
                                      ping_timeout=2) as ws:
            while time.monotonic() - t0 < seconds:
                try:
                    await asyncio.wait_for(ws.recv(), 1.0)
                    out["batches"] += 1
                except asyncio.TimeoutError:
                    pass
                if ws.latency != out["latency"]:
                    out["pongs"] += 1
                    out["latency"] = ws.latency
    except websockets.ConnectionClosed as e:
        out["closed"] = e.rcvd.code if e.rcvd else "no close frame"
    out["connected_s"] = time.monotonic() - t0


def main():
    build = sys.argv[1]
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 300.0
    log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
    run = subprocess.Popen([os.path.join(build, "hilsim"), "run", "-q", "--link",
                            "udp:127.0.0.1:0", "--web", "127.0.0.1:0",
                            "-T", str(seconds + 5)], stderr=log, stdout=subprocess.DEVNULL)
    url = None
    for _ in range(400):
        m = re.search(r"live view on http://(\S+?)/", open(log.name).read())
        if m:
            url = f"ws://{m.group(1)}/ws"
            break
        time.sleep(0.025)
    if not url:
        run.kill()
        sys.exit("web_soak: hilsim run printed no live view address: " + open(log.name).read())
    out = {}
    asyncio.run(read(url, seconds, out))
    run.terminate()
    run.wait(30)
    os.unlink(log.name)
    print(f"web_soak: {seconds:.0f} s asked; connected {out['connected_s']:.1f} s, "
          f"{out['batches']} batches, {out['pongs']} PONG latencies seen (pings every 0.5 s), "
          f"last {out['latency'] * 1e3:.2f} ms; closed: {out['closed'] or 'by the reader, at the end'}")
    sys.exit(0 if out["closed"] is None and out["connected_s"] >= seconds - 1 else 1)


main()
