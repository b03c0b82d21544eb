"""Checks the frames can_peer.py received from hilsim byte for byte: each
one rebuilt here from hilsim's trace of the same run, packed with
python3-canmatrix and sealed with can_peer's own CRC-8.

usage: check_peer.py PEER.json TRACE.csv DBC   (exit 1 with the first mismatch)

Which trace row a frame reports: the reply to step k carries the state
after it (row k+1: counts, speed, current) with the voltage applied over
it and the reply's status (row k).
"""

import csv
import json
import math
import struct
import sys

import canmatrix.formats

from can_peer import e2e_crc


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main() -> None:
    peer = json.load(open(sys.argv[1]))
    rows = [r for r in csv.DictReader(open(sys.argv[2])) if r["axis"] == "0"]
    db = canmatrix.formats.loadp_flat(sys.argv[3])
    counts, tele = db.frame_by_name("MotorCounts"), db.frame_by_name("MotorTelemetry")
    step, n_counts, n_tele, alive = 0, 0, 0, 0
    for can_id, hexdata in peer["frames"]:
        data = bytes.fromhex(hexdata)
        if can_id == tele.arbitration_id.id:
            # sent after its step's counts frame: it belongs to the step before `step`
            after, during = rows[step], rows[step - 1]
            rpm = f32(float(after["omega_rad_s"])) * 60.0 / (2 * math.pi)
            raw = {
                "Speed0": round(rpm / 0.25),
                "Current0": round(f32(float(after["current_A"])) / 0.01),
                "Voltage0": round(f32(float(during["voltage_V"])) / 0.02),
                "Status": int(during["status"]),
            }
            want = bytes(tele.encode(raw))
            n_tele += 1
        elif can_id == counts.arbitration_id.id:
            c = int(rows[step + 1]["counts"])
            raw = {"Counts0": c, "Counts1": 0, "CntAlive": alive % 16, "CntCrc": 0}
            raw["CntCrc"] = e2e_crc(counts, bytes(counts.encode(raw)), "CntCrc", counts.arbitration_id.id)
            want = bytes(counts.encode(raw))
            alive += 1
            n_counts += 1
        else:
            sys.exit(f"check_peer: a frame of id 0x{can_id:x} that hilsim does not send")
        if data != want:
            sys.exit(f"check_peer: step {step}: frame 0x{can_id:x} is {data.hex()}, the DBC and the trace say {want.hex()}")
        if can_id == counts.arbitration_id.id:
            step += 1  # the counts frame closes each step's frames (can_peer waits for it)
    # telemetry at the first reply (after step 1), then at steps 10, 20, ...
    if n_counts != peer["sent"] or n_tele != 1 + peer["sent"] // 10:
        sys.exit(f"check_peer: {n_counts} counts and {n_tele} telemetry frames for {peer['sent']} steps")
    print(f"check_peer: {n_counts} counts and {n_tele} telemetry frames match byte for byte")


if __name__ == "__main__":
    main()
