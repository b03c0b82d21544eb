#!/bin/sh
# Campaign wall time, all in one run: a 1000-run campaign of step-load
# (1 s at 1 kHz; 1000 draws of R around its datasheet value):
#   - sequential (-j 1) over lockstep UDP (hilsim-ecu, kind = reference);
#   - -j 2 over lockstep UDP;
#   - in process (kind = builtin), -j 2;
# then the per-run overhead of each engine (local pool, GNU parallel, a
# one-node Slurm), from 200 in-process runs: (wall x jobs - the runs' own
# seconds) / runs. And bench_inproc: plant-plus-ECU steps/s, no campaign.
# The issue's goal: in-process -j 2 at least 50 times faster than
# sequential over UDP. Slurm needs root (scripts/slurm-local.sh).
#   usage: bench/campaign.sh [BUILD]
set -eu
build=${1:-build}
hs=$build/hilsim
src=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'sh "$src/scripts/slurm-local.sh" stop >/dev/null 2>&1 || true; rm -rf "$tmp"' EXIT
plan() { # KIND RUNS
	cat >"$tmp/$1.ini" <<PLAN
[campaign]
seed = 11
draws = $2
scenarios = $src/examples/scenarios/step-load.ini
[grid]
ecu.kind = $1
[draw]
motor.R_ohm = normal(1.0, 0.03) * nominal
PLAN
}
wall() { # OUT ARGS... : seconds of one campaign run
	out=$1
	shift
	t0=$(date +%s.%N)
	"$hs" campaign run -q -o "$out" "$@" >/dev/null 2>&1 || true
	t1=$(date +%s.%N)
	awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }'
}
in_run() { # OUT: the runs' own seconds, summed
	cat "$1"/*/result.json | sed -n 's/.*"seconds": \([0-9.]*\).*/\1/p' | awk '{ s += $1 } END { printf "%.3f", s }'
}
plan reference 1000
plan builtin 1000
seq=$(wall "$tmp/seq" -j 1 "$tmp/reference.ini")
udp2=$(wall "$tmp/udp2" -j 2 "$tmp/reference.ini")
inp2=$(wall "$tmp/inp2" -j 2 "$tmp/builtin.ini")
echo "| 1000 runs of step-load (1 s at 1 kHz) | wall s | runs/s | vs sequential UDP |"
echo "|---|---:|---:|---:|"
for row in "sequential, lockstep UDP:$seq" "-j 2, lockstep UDP:$udp2" "-j 2, in process (builtin):$inp2"; do
	label=${row%:*}
	t=${row##*:}
	awk -v l="$label" -v t="$t" -v s="$seq" 'BEGIN { printf "| %s | %.2f | %.0f | %.1fx |\n", l, t, 1000 / t, s / t }'
done
echo
plan builtin 200
sh "$src/scripts/slurm-local.sh" start >/dev/null
SLURM_CONF=$(sh "$src/scripts/slurm-local.sh" conf)
export SLURM_CONF
echo "| engine (200 in-process runs, -j 2) | wall s | the runs' own s | overhead ms a run |"
echo "|---|---:|---:|---:|"
for e in local parallel slurm; do
	t=$(wall "$tmp/ov-$e" -j 2 --engine $e "$tmp/builtin.ini")
	r=$(in_run "$tmp/ov-$e")
	awk -v e="$e" -v t="$t" -v r="$r" 'BEGIN { printf "| %s | %.2f | %.2f | %.1f |\n", e, t, r, (t * 2 - r) / 200 * 1e3 }'
done
echo
"$build/bench_inproc"
