#!/bin/sh
# In-process SIL against lockstep over UDP: the same scenario (step-load,
# stretched to 20 s of sim time = 20001 steps at 1 kHz) with [ecu] kind =
# builtin (plant and reference ECU in one loop) and kind = reference
# (hilsim-ecu over lockstep UDP). Prints the median wall time of 5 runs
# each, and plant-plus-ECU steps per second.
#   usage: bench/inproc.sh [BUILD]
set -eu
build=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
src=$(dirname "$0")/../examples/scenarios/step-load.ini
sed 's/^duration_s = .*/duration_s = 20/' "$src" >"$tmp/udp.ini"
sed 's/^kind = reference/kind = builtin/' "$tmp/udp.ini" >"$tmp/inproc.ini"
median() { sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
for kind in inproc udp; do
	for k in 1 2 3 4 5; do
		/usr/bin/time -f "%e" -o "$tmp/t" "$build/hilsim" test -q --no-plot -o "$tmp/o" "$tmp/$kind.ini" >/dev/null
		cat "$tmp/t"
	done | median >"$tmp/$kind.med"
done
i=$(cat "$tmp/inproc.med")
u=$(cat "$tmp/udp.med")
echo "| ECU | wall s (median of 5) | steps/s |"
echo "|---|---:|---:|"
awk -v t="$i" 'BEGIN { printf "| builtin, in process | %.2f | %.0f |\n", t, 20001 / t }'
awk -v t="$u" 'BEGIN { printf "| hilsim-ecu over lockstep UDP | %.2f | %.0f |\n", t, 20001 / t }'
awk -v a="$i" -v b="$u" 'BEGIN { printf "\nin process is %.1f times faster (whole runs: start-up, trace CSV and judging included)\n", b / a }'
