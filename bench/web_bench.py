#!/usr/bin/python3
"""What the live view costs the real-time loop (bench/web.sh runs this).

A 1 kHz, 4-axis free-run session (hilsim run -p 80 --mlockall, its
real-time thread on CPU 1, hilsim-ecu at the same priority on CPU 1) of S
seconds, in five variants alternated round by round in a rotating order, so
that the VM's drift hits each alike:
  plain    no --web, no --stream
  trace    no view, --trace /dev/null: the rows the view needs, pushed by
           the real-time thread, drained and written nowhere
  feed     --web with a WebSocket client (python3-websockets) reading the
           feed: hilsim's whole side of the view, without a renderer
  browser  --web with Debian's chromium attached (tests/web/browser.mjs),
           kept on CPU 0 (taskset), as a bench keeps its GUI off the RT core
  stream   the browser, and --stream udp (100 samples/s) read by this script
For each run: wake latency p50/p99/p99.9 and overruns from hilsim run's
summary table; the CPU of hilsim's web threads (hs-web, hs-web-tx,
hs-web-rx and libmicrohttpd's connection threads, hs-web-http) and of chromium's processes over the run, from /proc; the
page's frames per second (draws over the seconds it watched).
Then the medians per variant and the median of the per-round p99 ratios.

usage: web_bench.py BUILD_DIR SOURCE_DIR ROUNDS SECONDS
"""
import json
import os
import re
import socket
import statistics as st
import subprocess
import sys
import threading
import time

build, src = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
rounds, secs = int(sys.argv[3]), float(sys.argv[4])
hs, ecu = os.path.join(build, "hilsim"), os.path.join(build, "hilsim-ecu")
browser = os.path.join(src, "tests", "web", "browser.mjs")
tick = os.sysconf("SC_CLK_TCK")


def cpu_of_threads(pid, pattern):
    """utime + stime (s) of the threads of pid whose name matches."""
    total = 0.0
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                s = f.read()
            name = s[s.index("(") + 1:s.rindex(")")]
            if re.match(pattern, name):
                fields = s[s.rindex(")") + 2:].split()
                total += (int(fields[11]) + int(fields[12])) / tick
    except (FileNotFoundError, ProcessLookupError):
        pass
    return total


def cpu_of_chromium():
    """utime + stime (s) of each chromium process now, by pid."""
    out = {}
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            with open(f"/proc/{p}/stat") as f:
                s = f.read()
            if "chrom" not in s[s.index("(") + 1:s.rindex(")")]:
                continue
            fields = s[s.rindex(")") + 2:].split()
            out[p] = (int(fields[11]) + int(fields[12])) / tick
        except (FileNotFoundError, ProcessLookupError, ValueError):
            pass
    return out


def one(variant):
    args = [hs, "run", "--link", "udp:127.0.0.1:0", "--axes", "4", "-T", str(secs),
            "--priority", "80", "--affinity", "1", "--mlockall", "--start-on-command", "0.1"]
    udp = None
    if variant == "trace":
        args += ["--trace", "/dev/null"]
    elif variant != "plain":
        args += ["--web", "127.0.0.1:0"]
    if variant == "stream":
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        udp.bind(("127.0.0.1", 0))
        udp.settimeout(0.2)
        args += ["--stream", f"udp:127.0.0.1:{udp.getsockname()[1]}", "--stream-rate", "100"]
    log = open(f"/tmp/hs-web-bench-{variant}.log", "w+")
    run = subprocess.Popen(args, stderr=log, stdout=subprocess.DEVNULL)
    url = None
    for _ in range(500):  # bound (and serving its page) before the ECU's HELLO
        log.seek(0)
        text = log.read()
        m = re.search(r"live view on (\S+)", text)
        p = re.search(r"\(port (\d+)\)", text)
        if p and (m or variant in ("plain", "trace")):
            url, port = m and m.group(1), int(p.group(1))
            break
        time.sleep(0.01)
    b = None
    if url and variant == "feed":
        got_ws = [0]

        def ws_reader():
            import asyncio
            import websockets

            async def main():
                async with websockets.connect(url.replace("http://", "ws://") + "ws",
                                              max_size=None) as ws:
                    async for _ in ws:
                        got_ws[0] += 1
            try:
                asyncio.run(main())
            except Exception:
                pass
        threading.Thread(target=ws_reader, daemon=True).start()
        url = None  # no browser
    if url:
        b = subprocess.Popen(["taskset", "-c", "0", "node", browser, url, "/tmp/hs-web-bench.png", "--seconds",
                              str(secs - 1.0), "--timeout", str(secs + 30)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             cwd=os.path.dirname(browser))
        if b.stdout.readline().strip() != "ready":
            sys.exit("bench: the browser did not open the page")
    got = [0]
    stop = threading.Event()
    if udp:
        def rx():
            while not stop.is_set():
                try:
                    udp.recv(4096)
                    got[0] += 1
                except socket.timeout:
                    pass
        threading.Thread(target=rx, daemon=True).start()
    c0 = cpu_of_chromium()
    e = subprocess.Popen(["taskset", "-c", "1", "chrt", "-f", "80", ecu, "--link", f"udp:127.0.0.1:{port}",
                          "-T", str(secs + 0.5)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    t0 = time.time()
    web_cpu = 0.0
    c1 = dict(c0)
    while run.poll() is None:  # the last reading before the threads (and tabs) go
        web_cpu = max(web_cpu, cpu_of_threads(run.pid, r"hs-web"))
        c1.update(cpu_of_chromium())
        time.sleep(0.1)
    wall = time.time() - t0
    chromium_s = sum(c1[p] - c0.get(p, 0.0) for p in c1)
    e.wait(30)
    fps = None
    if b:
        out, _ = b.communicate(timeout=60)
        res = json.loads(out.strip().splitlines()[-1])
        fps = res["draws"] / (secs - 1.0)
    stop.set()
    log.seek(0)
    text = log.read()
    m = re.search(r"wake latency\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)", text)
    o = re.search(r"overruns (\d+)", text)
    if not m or not o:
        sys.exit("bench: no summary from hilsim run:\n" + text)
    return {"p50": float(m.group(3)), "p99": float(m.group(4)), "p999": float(m.group(5)),
            "overruns": int(o.group(1)), "web_cpu_pct": 100 * web_cpu / wall,
            "chromium_cpu_pct": 100 * chromium_s / wall if b else None, "fps": fps,
            "datagrams_per_s": got[0] / secs if udp else None}


variants = ["plain", "trace", "feed", "browser", "stream"]
res = {v: [] for v in variants}
for r in range(rounds):
    order = variants[r % 5:] + variants[:r % 5]
    for v in order:
        res[v].append(one(v))
        print(f"round {r + 1} {v}: {res[v][-1]}", file=sys.stderr, flush=True)


def med(v, k):
    xs = [x[k] for x in res[v] if x[k] is not None]
    return st.median(xs) if xs else None


print(f"{rounds} rounds of {secs:g} s, 1 kHz, 4 axes, SCHED_FIFO 80 on CPU 1, variants "
      "alternated (the browser on CPU 0)")
print("| variant | wake p50 us | p99 us | p99.9 us | overruns | web threads CPU % "
      "| chromium CPU % | page frames/s |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for v in variants:
    f = lambda k, fmt: (fmt % med(v, k)) if med(v, k) is not None else "-"
    print(f"| {v} | {f('p50', '%.0f')} | {f('p99', '%.0f')} | {f('p999', '%.0f')} "
          f"| {f('overruns', '%.0f')} | {f('web_cpu_pct', '%.2f')} "
          f"| {f('chromium_cpu_pct', '%.0f')} | {f('fps', '%.1f')} |")
for v in ("trace", "feed", "browser", "stream"):
    ratios = [w["p99"] / p["p99"] for p, w in zip(res["plain"], res[v]) if p["p99"] > 0]
    added = [w["overruns"] - p["overruns"] for p, w in zip(res["plain"], res[v])]
    print(f"{v} / plain, paired per round: p99 ratio median {st.median(ratios):.2f} "
          f"(min {min(ratios):.2f}, max {max(ratios):.2f}); overruns added, median "
          f"{st.median(added):+.0f}")
dg = med("stream", "datagrams_per_s")
if dg is not None:
    print(f"stream: {dg:.1f} datagrams/s received at --stream-rate 100")
