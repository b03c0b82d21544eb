#!/bin/sh
# The FMU figures (bench/bench_fmu.c): the exported motor FMU's doStep
# against the native plant step, and the FMU plant's cost per HIL period
# against the motor bank's, in one process.
# usage: sh bench/fmu.sh [BUILD]
set -eu
build=$(cd "${1:-build}" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/hilsim" fmu --dt 1e-4 -o "$tmp/motor.fmu" 2>/dev/null
"$build/bench_fmu" "$tmp/motor.fmu" "$(dirname "$0")/../examples/fmi/motor-map.ini"

# The import's two modes, one step (sets, reads before and after, doStep)
# as hilsim sim's warm-up times it: in hilsim's process, and in its helper
# process (the default, --fmu-helper: two futex round trips a step)
# against --fmu-in-process. Five runs each,
# alternated; the p50 and p99 of each run's 200 warm-up steps.
echo
echo "FMU plant step, --fmu-in-process against the helper (hilsim sim's warm-up, 200 steps a run):"
for run in 1 2 3 4 5; do
	for mode in in-process helper; do
		flag=--fmu-helper
		[ $mode = in-process ] && flag=--fmu-in-process
		"$build/hilsim" sim -q --plant "$tmp/motor.fmu" --map "$(dirname "$0")/../examples/fmi/motor-map.ini" \
			$flag --dt 1e-4 -T 0.001 -o /dev/null 2>&1 |
			sed -n "s/.*warm-up steps: p50 \([0-9.]*\) us, p99 \([0-9.]*\) us.*/  run $run $mode: p50 \1 us, p99 \2 us/p"
	done
done
