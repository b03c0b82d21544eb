"""Step-response figures of a hilsim trace (t_s, omega_rad_s columns),
computed here, independently of the code under test: rise time (10 % to
90 %), settling time (last exit from a +-2 % band), overshoot and the final
error over the last 50 ms before the step's end.

usage: step_metrics.py TRACE.csv STEP_AT_S END_S SETPOINT_RPM  -> one JSON line
The times are the ECU's: the row's command in force, numbered from 1 by
hilsim as they arrive, was sent at (cmd_seq - 1) x 1 ms of the ECU's clock.
(Plant time would do in lockstep; in free-run on a stalling kernel hilsim
gives up late steps beyond its catch-up limit, and plant time falls behind
the ECU's.) Rows before the first command are left out.
"""

import csv
import json
import math
import sys


def main() -> None:
    path, t0, t1, sp = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    t, rpm = [], []
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if int(r.get("axis", 0)) == 0]
    if not any(int(r["cmd_seq"]) > 0 for r in rows):
        sys.exit(f"step_metrics: {path}: no command ever arrived")
    for row in rows:
        if int(row["cmd_seq"]) == 0:
            continue
        x = (int(row["cmd_seq"]) - 1) * 1e-3
        if t0 <= x <= t1:
                t.append(x - t0)
                rpm.append(float(row["omega_rad_s"]) * 60 / (2 * math.pi))
    if not t:
        sys.exit(f"step_metrics: no rows of {path} in [{t0}, {t1}]")
    lo = next((a for a, v in zip(t, rpm) if v >= 0.1 * sp), math.inf)
    hi = next((a for a, v in zip(t, rpm) if v >= 0.9 * sp), math.inf)
    out_band = [a for a, v in zip(t, rpm) if abs(v - sp) > 0.02 * sp]
    tail = [v for a, v in zip(t, rpm) if a >= t[-1] - 0.05]
    print(json.dumps({
        "rise_ms": (hi - lo) * 1e3,
        "settle_ms": (out_band[-1] if out_band else 0.0) * 1e3,
        "overshoot_pct": max(0.0, 100 * (max(rpm) - sp) / sp),
        "final_err_pct": 100 * abs(sum(tail) / len(tail) - sp) / sp,
        "rows": len(t),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
