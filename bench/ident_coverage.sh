#!/bin/sh
# How often identify's 95 % intervals hold the truth, on logs made by a
# model that is not hilsim's (tests/ident/reference_motor.py: SciPy,
# LSODA between the voltage's switches, stops located as events, static
# and Stribeck friction). Cases: 2 motors (big: 24 V, L/R 0.4 ms, 4000
# cpr; small: 12 V, L/R 75 us, 512 cpr) x 2 rates (1 kHz, 6 s logs;
# 10 kHz, 2 s logs) x 3 noise models on the current (1 % of the reading;
# additive, 1 % of its RMS; none, the counts' quantisation only), N seeds
# each. Every log is identified from its counts (--cpr), as an ECU logs it.
# For each case and parameter: the intervals holding the truth, the mean
# error beside the mean standard error, then the pooled coverage.
# usage: sh bench/ident_coverage.sh [BUILD] [N]   (default build, 40)
#   LOGS=DIR keeps the logs in DIR and reuses those already there (the
#   SciPy model takes 2-3 s a log).
set -eu
hs=$(cd "${1:-build}" && pwd)/hilsim
n=${2:-40}
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
logs=${LOGS:-$tmp/logs}
mkdir -p "$logs"
ref="$root/tests/ident/reference_motor.py"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) CPUs" >&2
# the logs, two at a time
for m in big small; do
	for rate in 1000 10000; do
		dur=6
		[ "$rate" = 1000 ] || dur=2
		for s in $(seq 1 "$n"); do
			f="$logs/$m-$rate-$s"
			[ -f "$f.counts.csv" ] || echo "$m $rate $s $f $dur"
		done
	done
done | xargs -r -P 2 -L 1 sh -c '/usr/bin/python3 "$0" "$1" "$2" "$3" all "$4" --duration "$5" && printf . >&2' "$ref"
echo >&2
for m in big small; do
	cpr=$(/usr/bin/python3 "$ref" "$m" --print-truth | awk '$1 == "cpr" { print $2 }')
	for rate in 1000 10000; do
		for noise in reading additive counts; do
			for s in $(seq 1 "$n"); do
				"$hs" identify --cpr "$cpr" "$logs/$m-$rate-$s.$noise.csv" \
					>"$tmp/$m-$rate-$noise-$s.txt" 2>&1 || true
			done
		done
	done
done
/usr/bin/python3 - "$tmp" "$n" "$ref" <<'EOT'
import re, statistics as st, subprocess, sys
d, n, ref = sys.argv[1], int(sys.argv[2]), sys.argv[3]
num = r"(-?[0-9.]+(?:e[-+]?\d+)?)"
names = ["R_ohm", "L_H", "Kt_Nm_per_A", "J_kg_m2", "b_Nm_s_per_rad", "tau_coulomb_Nm"]
pool = {k: [0, 0] for k in names}
print("| motor | rate | current noise | " + " | ".join(names) + " |")
print("|---|---|---|" + "---:|" * len(names))
for m in ["big", "small"]:
    truth = {}
    for line in subprocess.run(["/usr/bin/python3", ref, m, "--print-truth"], capture_output=True,
                               text=True, check=True).stdout.splitlines():
        k, v = line.split()
        truth[k] = float(v)
    for rate in [1000, 10000]:
        for noise in ["reading", "additive", "counts"]:
            cells = []
            for k in names:
                v = truth[k]
                hit, err, se = 0, [], []
                for s in range(1, n + 1):
                    t = open(f"{d}/{m}-{rate}-{noise}-{s}.txt").read()
                    mm = re.search(r"^\s+" + re.escape(k) + r"\s+" + num + r" \+- " + num + r"\s+\[" +
                                   num + ", " + num + r"\]", t, re.M)
                    if not mm:
                        continue
                    val, e, lo, hi = (float(mm.group(i)) for i in range(1, 5))
                    hit += lo <= v <= hi
                    err.append((val - v) / v)
                    se.append(e / v)
                if not err:
                    cells.append("not determined")
                    continue
                pool[k][0] += hit
                pool[k][1] += len(err)
                cells.append(f"{hit}/{n}: {100 * st.mean(err):+.2g} % (se {100 * st.mean(se):.2g} %)")
            print(f"| {m} | {rate // 1000} kHz | {noise} | " + " | ".join(cells) + " |")
print()
print("pooled: " + ", ".join(f"{k} {h}/{t} ({100 * h / t:.0f} %)" if t else f"{k} -"
                              for k, (h, t) in pool.items()))
EOT
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
