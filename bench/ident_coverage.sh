#!/bin/sh
# How often identify's 95 % intervals hold the truth: N held-out round
# trips (excite with seed s, sim a 12 V, 512-count motor with L and both
# frictions at 1 kHz, its counts and its current with 1 % Gaussian noise of
# seed s, identify), each parameter's coverage and the spread of its
# relative error over the N logs beside its median standard error. Each log
# is identified twice: as it is, and with the motor's L given (--fix-L, as
# from a datasheet), which L/R = 75 us at 1 kHz cannot show.
# usage: sh bench/ident_coverage.sh [BUILD] [N]   (default build, 40)
set -eu
hs=$(cd "${1:-build}" && pwd)/hilsim
n=${2:-40}
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$root/tests/ident/small-12v.ini" "$tmp/m.ini"
for s in $(seq 1 "$n"); do
	"$hs" excite --type prbs -T 6 --dt 1e-3 --seed "$s" -o "$tmp/x.csv"
	"$hs" sim -q --motor "$tmp/m.ini" --dt 1e-3 --duration 6 --duty-file "$tmp/x.csv" -o "$tmp/o.csv"
	awk -F, -v OFS=, -v seed="$s" -v rel=0.01 -f "$root/tests/ident/noisy_counts_log.awk" \
		"$tmp/o.csv" >"$tmp/c.csv"
	"$hs" identify --cpr 512 "$tmp/c.csv" >"$tmp/id$s.txt" 2>&1 || true
	"$hs" identify --cpr 512 --fix-L 0.6e-3 "$tmp/c.csv" >"$tmp/idL$s.txt" 2>&1 || true
	printf '.' >&2
done
echo >&2
/usr/bin/python3 - "$tmp" "$n" <<'EOT'
import re, statistics as st, sys
d, n = sys.argv[1], int(sys.argv[2])
truth = {"g": 0.0125 / (8 * 1.2e-6), "p": (0.0125**2 / 8 + 1e-7) / 1.2e-6, "R_ohm": 8,
         "Kt_Nm_per_A": 0.0125, "J_kg_m2": 1.2e-6, "b_Nm_s_per_rad": 1e-7, "tau_coulomb_Nm": 2e-4}
num = r"(-?[0-9.]+(?:e[-+]?\d+)?)"
def table(pre):
  print("| parameter | intervals holding the truth | mean error | spread (sd) of the error | median standard error |")
  print("|---|---:|---:|---:|---:|")
  for k, v in truth.items():
    hit, err, se = 0, [], []
    for s in range(1, n + 1):
        t = open(f"{d}/{pre}{s}.txt").read()
        m = re.search(r"^\s+" + re.escape(k) + r"\b.*?" + num + r" \+- " + num + r"\s+\[" + num + ", " + num + r"\]", t, re.M)
        if not m:
            continue
        val, e, lo, hi = (float(m.group(i)) for i in range(1, 5))
        hit += lo <= v <= hi
        err.append((val - v) / v)
        se.append(e / v)
    if err:
        print(f"| {k} | {hit}/{len(err)} | {100 * st.mean(err):+.3g} % | {100 * st.pstdev(err):.3g} % | {100 * st.median(se):.3g} % |")
print("as logged:")
table("id")
print("\nwith the motor's L given (--fix-L 0.6e-3):")
table("idL")
EOT
