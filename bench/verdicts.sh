#!/bin/sh
# Verdicts on a quiet and on a loaded host, in one run: N repetitions of
#   - hilsim pil (make pil's run: lockstep, the demo's profile),
#   - the seven examples on the PIL firmware (hilsim test --set ecu.kind=pil),
#   - in User-Mode Linux: the CAN demo in lockstep and in real time, and the
#     CAN scenarios (lockstep),
# first with the machine as it is, then beside stress-ng --cpu 2. Prints a
# table of pass / fail / inconclusive per case, whether every lockstep PIL
# trace was byte-identical to the first quiet one, and the firmware's step
# profile. The goal: no false failure under load (every failure is the
# ECU's or the scenario's), lockstep traces identical, at most 5 %
# inconclusive when quiet.
#   usage: bench/verdicts.sh [BUILD] [N] [OUT]
set -u
build=${1:-build}
n=${2:-3}
out=${3:-bench-verdicts-out}
hs=$build/hilsim
src=$(cd "$(dirname "$0")/.." && pwd)
rm -rf "$out"
mkdir -p "$out"
res=$out/results.txt # PHASE CASE VERDICT, one line per run
: >"$res"

verdict_of_rc() { # hilsim's exit codes: 0 pass, 1 fail, 3 inconclusive (host)
	case $1 in 0) echo pass ;; 3) echo inconclusive ;; *) echo fail ;; esac
}

one_rep() { # PHASE REP
	ph=$1
	i=$2
	d=$out/$ph/$i
	mkdir -p "$d"
	"$hs" pil -o "$d/pil" --no-compare --no-plot >"$d/pil.out" 2>&1
	echo "$ph pil $(verdict_of_rc $?)" >>"$res"
	"$hs" test -q --no-plot -o "$d/scn" --set ecu.kind=pil "$src"/examples/scenarios/*.ini \
		>"$d/scn.out" 2>&1
	for s in "$d/scn"/*/summary.txt; do
		name=$(basename "$(dirname "$s")")
		v=$(sed -n 's/^verdict: \([A-Z]*\).*/\1/p' "$s" | tr 'A-Z' 'a-z')
		[ "$v" = error ] && v=fail
		echo "$ph pil:$name ${v:-fail}" >>"$res"
	done
	# one User-Mode Linux boot: its root is read-only, so it writes to /run
	# and prints the exit codes
	(cd "$src" && scripts/uml-can.sh sh -c "
		$build/hilsim demo --lockstep --link can:vcan0 --no-plot -o /run/dl >/dev/null 2>&1; echo \"rc can-demo-lockstep \$?\"
		$build/hilsim demo --link can:vcan0 --no-plot -o /run/dr >/dev/null 2>&1; echo \"rc can-demo-realtime \$?\"
		for f in examples/can/scenarios/*.ini; do
			$build/hilsim test -q --no-plot -o /run/cs \$f >/dev/null 2>&1; echo \"rc can:\$(basename \$f .ini) \$?\"
		done") >"$d/uml.out" 2>&1
	sed -n 's/^rc \([^ ]*\) \([0-9]*\).*/\1 \2/p' "$d/uml.out" | while read -r c rc; do
		echo "$ph $c $(verdict_of_rc "$rc")" >>"$res"
	done
	grep -q '^rc ' "$d/uml.out" || echo "$ph uml-boot fail" >>"$res"
}

for ph in quiet loaded; do
	stress=
	if [ $ph = loaded ]; then
		stress-ng --cpu 2 >/dev/null 2>&1 &
		stress=$!
		sleep 2
	fi
	for i in $(seq 1 "$n"); do
		echo "$ph $i/$n: $(cut -d' ' -f1-3 /proc/loadavg) load" >&2
		one_rep $ph "$i"
	done
	[ -n "$stress" ] && kill "$stress" 2>/dev/null && wait "$stress" 2>/dev/null
done

echo "| case | quiet pass / fail / inconclusive | loaded pass / fail / inconclusive |"
echo "|---|---|---|"
cut -d' ' -f2 "$res" | awk '!seen[$0]++' | while read -r c; do
	row="| $c"
	for ph in quiet loaded; do
		p=$(grep -c "^$ph $c pass$" "$res")
		f=$(grep -c "^$ph $c fail$" "$res")
		q=$(grep -c "^$ph $c inconclusive$" "$res")
		row="$row | $p / $f / $q"
	done
	echo "$row |"
done
echo
# lockstep traces: hilsim pil's, and each PIL scenario that ran in lockstep
same=0
all=0
ref=$out/quiet/1
for d in "$out"/quiet/* "$out"/loaded/*; do
	for t in pil/trace.csv $(cd "$ref" && grep -l "lockstep, virtual time" scn/*/summary.txt | sed 's/summary.txt$/trace.csv/'); do
		[ "$d" = "$ref" ] && continue
		all=$((all + 1))
		cmp -s "$ref/$t" "$d/$t" && same=$((same + 1))
	done
done
echo "PIL lockstep traces byte-identical to the first quiet run's: $same of $all"
q_inc=$(grep -c "^quiet .* inconclusive$" "$res")
q_all=$(grep -c "^quiet " "$res")
echo "inconclusive when quiet: $q_inc of $q_all runs; failures under load: $(grep -c '^loaded .* fail$' "$res")"
echo "step profile: $(sed -n 's/^ *\(control step over .*\)/\1/p' "$ref/pil.out")"
