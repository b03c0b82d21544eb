"""What a flood of WebSocket data costs the live view's server: one
hilsim run --web session with no ECU, CLIENTS raw clients (default 12) that
each open the feed from an address of their own (127.0.0.10 ...) and send MB megabytes (default 50) of one masked frame
that declares DECLARED megabytes (default 200), as fast as the server takes
them. Prints hilsim's resident memory before and at its peak (VmHWM), how
many clients the server closed and with which close code, and how many
bytes it took in all before it did (each client stops after 60 s).

usage: /usr/bin/python3 bench/web_flood.py BUILD [CLIENTS] [MB] [DECLARED]
"""

import base64
import os
import re
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time


def status(pid, key):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) // 1024  # MiB
    return -1


def client(port, mb, declared, out, k):
    c = socket.socket()
    c.bind((f"127.0.0.{10 + k}", 0))  # one address each: the per-address cap is not what is measured
    c.settimeout(30)
    c.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16))
    c.sendall(b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\n"
              b"Connection: Upgrade\r\nSec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n\r\n"
              % (port, key))
    got = b""
    while b"\r\n\r\n" not in got:
        part = c.recv(4096)
        if not part:
            break
        got += part
    if not got.startswith(b"HTTP/1.1 101"):
        out[k] = ("not upgraded", 0)
        return
    mask = os.urandom(4)
    rest = [got.split(b"\r\n\r\n", 1)[1]]

    def read():  # what the server says, while the data goes out: its batches, a close (0x88)
        try:
            while b"\x88" not in rest[0]:
                part = c.recv(65536)
                if not part:
                    break
                rest[0] += part
        except OSError:
            pass

    reader = threading.Thread(target=read)
    reader.start()
    c.sendall(bytes([0x82, 0x80 | 127]) + struct.pack(">Q", declared * 2**20) + mask)
    chunk = bytes(mask[i % 4] for i in range(4)) * (2**20 // 4)  # zeros, masked
    sent = 0
    t0 = time.monotonic()
    try:
        while sent < mb * 2**20 and time.monotonic() - t0 < 60 and b"\x88" not in rest[0]:
            c.sendall(chunk)
            sent += len(chunk)
    except OSError:
        pass
    reader.join(5)
    i = rest[0].find(b"\x88")  # the JSON batches are ASCII: no 0x88 in them
    code = struct.unpack(">H", rest[0][i + 2:i + 4])[0] if i >= 0 else (
        "still open" if reader.is_alive() else "closed, no close frame")
    out[k] = (code, sent)
    c.close()


def main():
    build = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 12
    mb = int(sys.argv[3]) if len(sys.argv) > 3 else 50
    declared = int(sys.argv[4]) if len(sys.argv) > 4 else 200
    log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
    run = subprocess.Popen([os.path.join(build, "hilsim"), "run", "-q", "--link",
                            "udp:127.0.0.1:0", "--web", "127.0.0.1:0", "-T", "600"],
                           stderr=log, stdout=subprocess.DEVNULL)
    port = None
    for _ in range(400):
        m = re.search(r"live view on http://127.0.0.1:(\d+)/", open(log.name).read())
        if m:
            port = int(m.group(1))
            break
        time.sleep(0.025)
    if not port:
        run.kill()
        sys.exit("web_flood: hilsim run printed no live view address: " + open(log.name).read())
    time.sleep(0.5)
    before = status(run.pid, "VmRSS")
    out = {}
    ts = [threading.Thread(target=client, args=(port, mb, declared, out, k)) for k in range(n)]
    t0 = time.monotonic()
    for t in ts:
        t.start()
    for t in ts:
        t.join(120)
    took = time.monotonic() - t0
    peak = status(run.pid, "VmHWM")
    run.terminate()
    run.wait(30)
    os.unlink(log.name)
    codes = {}
    for code, _ in out.values():
        codes[code] = codes.get(code, 0) + 1
    taken = sum(s for _, s in out.values())
    print(f"web_flood: {n} clients x {mb} MB of a frame declared {declared} MB: "
          f"RSS {before} MiB before, peak {peak} MiB; ends: {codes}; "
          f"{taken / 2**20:.0f} MB sent in {took:.1f} s")


main()
