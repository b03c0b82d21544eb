#!/usr/bin/python3
"""An identification log made by a model that is not hilsim's.

A DC motor with inductance, viscous, Coulomb, static and Stribeck friction,
integrated by SciPy (solve_ivp, LSODA with its Jacobian, rtol 1e-10) between the voltage's
switches, each rotor stop located as an event, the stuck rotor held until
its drive exceeds the static friction. Nothing here calls or imports
hilsim: the log is an oracle for `hilsim identify`.

The duty is a PRBS (numpy's generator, seeded), held for --hold seconds a
bit, between offset - amplitude and offset + amplitude; the row's voltage
is duty * Vbat, applied from the row's t to the next. The current is
sampled at the row's t with one of three noise models:
  reading   Gaussian, sd 1 % of the reading
  additive  Gaussian, sd 1 % of the current's RMS over the log
  counts    none: the encoder's quantisation is the only error
The angle is logged exactly (theta_rad) and as whole encoder counts.

usage: reference_motor.py MOTOR RATE_HZ SEED NOISE OUT.csv [--duration S]
  MOTOR: big (24 V, 2 ohm, 0.8 mH, 4000 cpr) or small (12 V, 8 ohm,
  0.6 mH, 512 cpr); --print-truth MOTOR prints its parameters as
  `name value` lines (the names hilsim identify reports).
"""
import argparse
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp

MOTORS = {
    # the 24 V motor of the coverage study: L/R = 0.4 ms
    "big": dict(Vbat=24.0, R=2.0, L=0.8e-3, K=0.045, J=2.2e-5, b=8e-6,
                tc=4e-3, ts=6e-3, ws=2.0, cpr=4000),
    # a small 12 V motor: L/R = 75 us
    "small": dict(Vbat=12.0, R=8.0, L=0.6e-3, K=0.0125, J=1.2e-6, b=1e-7,
                  tc=2e-4, ts=3e-4, ws=5.0, cpr=512),
}


def truth(m):
    return {"R_ohm": m["R"], "L_H": m["L"], "Kt_Nm_per_A": m["K"], "J_kg_m2": m["J"],
            "b_Nm_s_per_rad": m["b"], "tau_coulomb_Nm": m["tc"]}


def friction(m, w):
    """The sliding friction torque opposing w (Stribeck: tau_s at rest
    falling to tau_c with the speed scale ws)."""
    s = m["tc"] + (m["ts"] - m["tc"]) * math.exp(-((w / m["ws"]) ** 2))
    return math.copysign(s, w)


def simulate(m, rate_hz, duration_s, seed, hold_s=0.02, offset=0.5, amplitude=0.3):
    dt = 1.0 / rate_hz
    n = int(round(duration_s * rate_hz)) + 1
    t = np.arange(n) * dt
    rng = np.random.default_rng(seed)
    per_bit = max(1, int(round(hold_s / dt)))
    bits = rng.integers(0, 2, size=n // per_bit + 1)
    duty = offset + amplitude * (2.0 * bits[np.arange(n) // per_bit] - 1.0)
    V = duty * m["Vbat"]
    R, L, K, J, b = m["R"], m["L"], m["K"], m["J"], m["b"]

    def slip(_, x, v):
        i, w, _th = x
        return [(v - R * i - K * w) / L, (K * i - b * w - friction(m, w)) / J, w]

    def stuck(_, x, v):
        return [(v - R * x[0]) / L, 0.0, 0.0]

    def dfriction(w):
        e = math.exp(-((w / m["ws"]) ** 2))
        return math.copysign(1.0, w) * (m["ts"] - m["tc"]) * e * (-2.0 * w / m["ws"] ** 2)

    def slip_jac(_, x, v):
        return [[-R / L, -K / L, 0.0], [K / J, (-b - dfriction(x[1])) / J, 0.0],
                [0.0, 1.0, 0.0]]

    def stuck_jac(_, x, v):
        return [[-R / L, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]

    def stops(_, x, v):
        return x[1]
    stops.terminal = True

    def breaks(_, x, v):
        return abs(K * x[0]) - m["ts"]
    breaks.terminal = True

    x = np.zeros(3)
    held = True  # at rest: stuck until the drive exceeds tau_s
    out = np.empty((n, 3))
    k = 0
    while k < n:
        # the segment of constant voltage from row k
        e = k + 1
        while e < n and V[e] == V[k]:
            e += 1
        t0, t1, v = t[k], (t[e] if e < n else t[-1] + dt), V[k]
        want = t[k:e]
        done = 0
        tc = t0
        while True:
            if held and abs(K * x[0]) > m["ts"]:
                held = False
            f, jac, ev = (stuck, stuck_jac, breaks) if held else (slip, slip_jac, stops)
            sol = solve_ivp(f, (tc, t1), x, method="LSODA", args=(v,), events=ev, jac=jac,
                            dense_output=True, rtol=1e-10, atol=[1e-12, 1e-10, 1e-12])
            tend = sol.t[-1]
            sel = want[done:]
            sel = sel[sel <= tend] if sol.status == 1 else sel
            if len(sel):
                out[k + done:k + done + len(sel)] = sol.sol(sel).T
                done += len(sel)
            x = sol.y[:, -1].copy()
            if sol.status != 1:
                break
            # an event: a stop, or a breakaway (the rotor starts the way
            # its drive turns it, off the zero so the stop is not seen again)
            if tend <= tc:
                raise RuntimeError(f"no progress at t = {tc}")
            tc = tend
            if held:
                held = False
                x[1] = math.copysign(1e-12, K * x[0])
            else:
                x[1] = 0.0
                # stays stuck if the drive is within the static friction
                held = abs(K * x[0]) <= m["ts"]
                if not held:
                    # reverses at once: nudge past the zero
                    x[1] = math.copysign(1e-12, K * x[0])
            if tc >= t1:
                break
        k = e
    return t, duty, V, out


def write(path, t, duty, V, x, cpr, noise, seed):
    i, th = x[:, 0], x[:, 2]
    z = np.random.default_rng(10_000 + seed).standard_normal(len(t))
    if noise == "reading":
        i = i * (1 + 0.01 * z)
    elif noise == "additive":
        i = i + 0.01 * math.sqrt(float(np.mean(i * i))) * z
    counts = np.floor(th * cpr / (2 * math.pi)).astype(np.int64)
    with open(path, "w") as f:
        f.write("t_s,duty,voltage_V,current_A,theta_rad,counts\n")
        for r in range(len(t)):
            f.write(f"{t[r]:.9g},{duty[r]:.17g},{V[r]:.17g},{i[r]:.17g},{th[r]:.17g},"
                    f"{counts[r]}\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("motor", choices=sorted(MOTORS))
    ap.add_argument("rate_hz", type=float, nargs="?")
    ap.add_argument("seed", type=int, nargs="?")
    ap.add_argument("noise", choices=["reading", "additive", "counts", "all"], nargs="?",
                    help="all: OUT.reading.csv, OUT.additive.csv and OUT.counts.csv")
    ap.add_argument("out", nargs="?")
    ap.add_argument("--duration", type=float, default=6.0, help="seconds (default 6)")
    ap.add_argument("--print-truth", action="store_true",
                    help="print the motor's parameters and cpr, and exit")
    a = ap.parse_args()
    m = MOTORS[a.motor]
    if a.print_truth:
        for k, v in truth(m).items():
            print(k, repr(v))
        print("cpr", m["cpr"])
        print("Vbat_V", m["Vbat"])
        return 0
    if a.out is None:
        ap.error("RATE_HZ SEED NOISE OUT.csv are required")
    t, duty, V, x = simulate(m, a.rate_hz, a.duration, a.seed)
    for noise in (["reading", "additive", "counts"] if a.noise == "all" else [a.noise]):
        out = f"{a.out}.{noise}.csv" if a.noise == "all" else a.out
        write(out, t, duty, V, x, m["cpr"], noise, a.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
