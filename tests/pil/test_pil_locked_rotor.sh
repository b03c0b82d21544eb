#!/bin/sh
# examples/scenarios/locked-rotor.ini against the firmware in QEMU, judged
# with a bound made for PIL's timing. The file's 10 A holds in lockstep,
# where the ECU answers every reply before the next step: its limiter acts
# one period after the lock. In PIL's time-scaled free run the firmware's
# command can reach hilsim a period or more later when QEMU's UART thread
# is late (CI saw 10.14, 10.15 and 10.23 A), and every period late lets
# the current climb about 1.1 A more (19.6 A is the stall current without
# a limiter). So the PIL bound is not a constant written here: it is the
# peak the same control law reaches in lockstep with its replies
# LATE_CYCLES cycles late (a reply_delay fault from 0.3 s), measured first.
# A PIL run the host did not keep time for is inconclusive, and retried.
# usage: test_pil_locked_rotor.sh HILSIM SOURCE_DIR OUT_DIR
set -u
hs=$1
src=$2
out=$3
late_cycles=3
. "$src/tests/cli/lib.sh"

scn=$src/examples/scenarios/locked-rotor.ini
check "the scenario has the current-limit assertion this script relies on" \
	grep -q '^\[assert current-limit\]' "$scn"
# the lockstep run with late replies: its assertion is lifted to the stall
# current's order (50 A) so the run completes; only its trace is used
sed "s/^\[assert current-limit\]/[fault late]\ntype = reply_delay\nat_s = 0.3\ncycles = $late_cycles\n\n&/" \
	"$scn" >"$tmp/locked-rotor.ini"
"$hs" test -q --no-plot -o "$out/lockstep-late" --set assert.current-limit.max_A=50 \
	"$tmp/locked-rotor.ini"
check "the lockstep run with replies $late_cycles cycles late passes" test $? = 0
trace=$out/lockstep-late/locked-rotor/trace.csv
peak=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "current_A") k = i; next }
	{ c = $k + 0; if (c < 0) c = -c; if (c > m) m = c } END { printf "%.2f", m }' "$trace")
echo "PIL bound: lockstep with replies $late_cycles cycles late peaks at $peak A"
# a bound with a working limiter: under the stall current, over the 10 A
check "that peak is over lockstep's 10 A and under the 19.6 A stall current ($peak)" \
	awk -v p="$peak" 'BEGIN { exit !(p > 10 && p < 19) }'

# inconclusive (exit 3: the host did not keep time) is run again, twice
# at most; still inconclusive, it fails naming the host's counters
for try in 1 2 3; do
	"$hs" test -q --no-plot -o "$out/try$try" --set ecu.kind=pil \
		--set "assert.current-limit.max_A=$peak" "$scn"
	rc=$?
	[ $rc = 3 ] || break
	echo "inconclusive on try $try: $(sed -n 's/^host timing: //p' "$out/try$try"/*/summary.txt)"
done
check "locked-rotor on the firmware in QEMU, within $peak A (try $try, exit $rc)" test $rc = 0
finish
