#!/bin/sh
# The main job. Until the real-time engine and the ECU link exist this is
# the offline simulation of the re30-48v preset with a datasheet summary.
set -eu
build=${1:-build}
out=$build/demo
mkdir -p "$out"
echo "hilsim demo: re30-48v, duty 1 for 50 ms at dt = 10 us (zoh), trace in $out/sim.csv"
"$build/hilsim" sim --motor re30-48v --dt 1e-5 --duration 0.05 --duty 1 --every 10 --out "$out/sim.csv"
awk -F, 'NR > 1 { t = $1; w = $6; i = $4; if (i > imax) imax = i }
	END { printf "hilsim demo: after %.3f s: %.0f rpm (datasheet no-load 8490 rpm), peak current %.2f A (stall 19.6 A)\n", t, w * 60 / 6.283185307, imax }' "$out/sim.csv"
