#!/bin/sh
# docs/img/identify-example.png: the worked example of docs/identification.md
# (a PRBS on the re30-48v preset at 1 kHz, identified from its counts and
# current, with and without the datasheet's L), each identified config
# simulated again on the same duty, over the rows identify did not fit.
# usage: sh docs/img/identify-example.sh [BUILD]   (default build)
set -eu
hs=$(cd "${1:-build}" && pwd)/hilsim
out=$(cd "$(dirname "$0")" && pwd)/identify-example.png
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
"$hs" excite --type prbs -T 6 --out x.csv
"$hs" sim -q --motor re30-48v --dt 1e-3 --duration 6 --duty-file x.csv --out orig.csv
"$hs" identify --cpr 2000 --out id.ini orig.csv >id.txt
"$hs" identify --cpr 2000 --fix-L 0.513e-3 --out idL.ini orig.csv >idL.txt
"$hs" sim -q --motor id.ini --dt 1e-3 --duration 6 --duty-file x.csv --out again.csv
"$hs" sim -q --motor idL.ini --dt 1e-3 --duration 6 --duty-file x.csv --out againL.csv
/usr/bin/python3 - "$out" <<'EOT'
import sys
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

def load(f):
    return np.genfromtxt(f, delimiter=",", names=True)

o, a, b = load("orig.csv"), load("again.csv"), load("againL.csv")
keep = o["t_s"] >= 0.7 * o["t_s"][-1]  # the validation rows (--split 0.7)
t = o["t_s"][keep]
rng = np.ptp(o["omega_rad_s"][keep])
fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True, height_ratios=[3, 1])
ax[0].plot(t, o["omega_rad_s"][keep], lw=1.2, color="C0", label="log (re30-48v, L = 0.513 mH)")
for d, name, c in ((a, "identified (L from the log)", "C1"), (b, "identified with --fix-L 0.513e-3", "C2")):
    e = d["omega_rad_s"][keep] - o["omega_rad_s"][keep]
    nrmse = 100 * np.sqrt(np.mean(e * e)) / rng
    ax[0].plot(t, d["omega_rad_s"][keep], lw=0.8, ls="--", color=c,
               label=f"{name}: speed error {nrmse:.2f} % of its range (RMS)")
    ax[1].plot(t, e, lw=0.8, color=c)
ax[0].set_ylabel("speed, rad/s")
ax[0].legend(loc="lower right", fontsize=8)
ax[1].set_ylabel("error, rad/s")
ax[1].set_xlabel("t, s (the rows identify did not fit)")
fig.tight_layout()
fig.savefig(sys.argv[1], dpi=110)
EOT
echo "wrote $out"
