"""Python bench: Plant.step over a 1024-axis bank from Python, ns per
axis-step, beside bench_step's C figure for the same bank and work (each
axis's sample written every step), paired run by run; and simulate() of 1 s at 10 kHz, wall time. Medians of 9 runs.

usage: /usr/bin/python3 bench/bench_python.py BUILD   (HILSIM_LIB=BUILD)
"""

import re
import statistics
import subprocess
import sys
import time

import numpy as np

import hilsim

RUNS = 9


def c_figure(build: str) -> float:
    out = subprocess.run([f"{build}/bench_step", "--samples-only", "--steps-scale", "0.25"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    # the row that writes every axis's sample each step, as Plant.step does
    m = re.search(r"^zoh \+ samples\s+\S+\s+\S+\s+(\S+)\s*$", out, re.M)
    if not m:
        sys.exit(f"bench_python: no 'zoh + samples' row in bench_step's output:\n{out}")
    return float(m.group(1))


def python_figure(axes: int = 1024, steps: int = 2000) -> float:
    p = hilsim.Plant("re30-48v", n_axes=axes, dt_s=1e-4)
    duty = np.full(axes, 0.5)
    out = np.zeros(axes, dtype=hilsim.SAMPLE_DTYPE)
    runs = []
    for _ in range(RUNS):
        p.reset()
        t0 = time.perf_counter_ns()
        for _ in range(steps):
            p.step(duty, out=out)
        runs.append((time.perf_counter_ns() - t0) / (steps * axes))
    return statistics.median(runs)


def simulate_figure() -> float:
    runs = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        hilsim.simulate("re30-48v", 1.0, dt_s=1e-4, duration_s=1.0)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def main() -> None:
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    # paired: C, then Python, five times; the ratio of each pair, then medians
    pairs = [(c_figure(build), python_figure()) for _ in range(9)]
    c = statistics.median(x for x, _ in pairs)
    py = statistics.median(y for _, y in pairs)
    ratio = statistics.median(y / x for x, y in pairs)
    print("ns per axis-step, 1024-axis zoh bank, each sample written; 9 pairs (C run, Python run)")
    print(f"  C (bench_step 'zoh + samples')  median {c:6.2f}   ({', '.join(f'{x:.2f}' for x, _ in pairs)})")
    print(f"  Python Plant.step               median {py:6.2f}   ({', '.join(f'{y:.2f}' for _, y in pairs)})")
    print(f"  Python / C, median of the pairs' ratios: {ratio:.2f}   (goal <= 1.2)")
    print(f"simulate(1 s at 10 kHz, one axis): {1e3 * simulate_figure():.1f} ms wall, median of 9")


if __name__ == "__main__":
    main()
