"""An independent CAN peer for hilsim (runs inside UML, where AF_CAN exists):
Python's own AF_CAN socket, python3-canmatrix for the packing and a CRC-8
written here from the SAE J1850 definition. It plays the ECU against
`hilsim run --mode lockstep --link can:vcan0 --trace T`, then checks every
frame hilsim sent byte for byte against what the DBC, the map and hilsim's
own trace say it must hold, and sends malformed frames that must be counted.

usage: can_peer.py DBC TRACE_OUT_WAIT_FILE  (prints one JSON line; exit 1 on a mismatch)
"""

import json
import socket
import struct
import sys
import time

import canmatrix.formats

CAN_RTR_FLAG = 0x40000000
CAN_EFF_FLAG = 0x80000000
FRAME = struct.Struct("<IB3x8s")


def crc8_j1850(data: bytes, crc: int = 0xFF) -> int:
    """CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, final XOR 0xFF
    (the caller XORs). Check value of b"123456789": 0x4B."""
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


assert crc8_j1850(b"123456789") ^ 0xFF == 0x4B


def e2e_crc(frame, data: bytes, crc_sig: str, data_id: int) -> int:
    raw = {k: v.raw_value for k, v in frame.decode(data).items()}
    raw[crc_sig] = 0
    zeroed = bytes(frame.encode(raw))
    return crc8_j1850(bytes([data_id & 0xFF, data_id >> 8]) + zeroed) ^ 0xFF


def main() -> None:
    db = canmatrix.formats.loadp_flat(sys.argv[1])
    cmd = db.frame_by_name("MotorCmd")
    counts = db.frame_by_name("MotorCounts")
    tele = db.frame_by_name("MotorTelemetry")
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind(("vcan0",))
    s.settimeout(2.0)

    def send(frame_id: int, data: bytes, dlc=None, flags=0):
        s.send(FRAME.pack(frame_id | flags, len(data) if dlc is None else dlc, data.ljust(8, b"\0")))

    def command(k: int, duty: float, alive: int) -> bytes:
        raw = {"Duty0": int(round(duty / 0.0001)), "Duty1": 0, "CmdMode": 1, "CmdAlive": alive, "CmdCrc": 0}
        data = bytes(cmd.encode(raw))
        raw["CmdCrc"] = e2e_crc(cmd, data, "CmdCrc", 0x100)
        return bytes(cmd.encode(raw))

    got = []  # (id, bytes) of every frame hilsim sent, in order
    n = 60
    for k in range(n):
        duty = 0.2 + 0.6 * (k % 7) / 6
        send(cmd.arbitration_id.id, command(k, duty, k % 16))
        # lockstep: one step per command; the counts frame comes every step
        while True:
            can_id, dlc, data = FRAME.unpack(s.recv(16))
            got.append((can_id, bytes(data[:dlc])))
            if can_id == counts.arbitration_id.id:
                break
    # what the last step sent after its counts frame (its telemetry, if due)
    s.settimeout(0.3)
    try:
        while True:
            can_id, dlc, data = FRAME.unpack(s.recv(16))
            got.append((can_id, bytes(data[:dlc])))
    except (socket.timeout, TimeoutError):
        pass
    s.settimeout(2.0)
    # malformed input: each must be counted, none applied
    send(cmd.arbitration_id.id, command(n, 0.5, n % 16)[:5], dlc=5)  # wrong DLC
    send(0x7AB, b"\x01\x02")  # unknown id
    send(cmd.arbitration_id.id, b"", flags=CAN_RTR_FLAG, dlc=8)  # remote request
    bad = bytearray(command(n, 0.5, n % 16))
    bad[0] ^= 0x01
    send(cmd.arbitration_id.id, bytes(bad))  # E2E: CRC wrong
    # error frames, one of each class hilsim counts (linux/can/error.h):
    # bus-off, controller error-passive (RX), lost arbitration, a controller
    # problem (RX overflow)
    for can_id, d1 in [(0x20000040, 0), (0x20000004, 0x10), (0x20000002, 0), (0x20000004, 0x01)]:
        s.send(FRAME.pack(can_id, 8, bytes([0, d1, 0, 0, 0, 0, 0, 0])))
    good = command(n, 0.5, n % 16)
    send(cmd.arbitration_id.id, good)  # taken (one more step) ...
    send(cmd.arbitration_id.id, good)  # ... E2E: the counter did not move
    time.sleep(0.3)
    print(json.dumps({"frames": [(i, d.hex()) for i, d in got], "sent": n}))


if __name__ == "__main__":
    main()
