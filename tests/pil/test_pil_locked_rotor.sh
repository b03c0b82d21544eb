#!/bin/sh
# examples/scenarios/locked-rotor.ini against the firmware in QEMU, in
# lockstep (the default for PIL): the firmware answers each reply before the
# next step, as the host ECU does in lockstep, so the file's own 10 A bound
# holds, with no retry (a lockstep run does not depend on the host's load).
# The oracle beside it: the same scenario against hilsim-ecu, the law in
# double on the host; the firmware's float32 law must reach the same peak
# current to 1 %, and the same stall cut-off time to a period.
# usage: test_pil_locked_rotor.sh HILSIM SOURCE_DIR OUT_DIR
set -u
hs=$1
src=$2
out=$3
. "$src/tests/cli/lib.sh"

scn=$src/examples/scenarios/locked-rotor.ini
check "the scenario has the current-limit assertion this test relies on" \
	grep -q '^\[assert current-limit\]' "$scn"
"$hs" test -q --no-plot -o "$out/host" "$scn"
check "the host ECU passes it" test $? = 0
"$hs" test -q --no-plot -o "$out/pil" --set ecu.kind=pil "$scn"
rc=$?
check "the firmware in QEMU passes it as written (exit $rc)" test $rc = 0
check "in lockstep, virtual time" grep -q "^scenario locked-rotor .*, lockstep, virtual time," \
	"$out/pil/locked-rotor/summary.txt"
peak() { awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "current_A") k = i; next }
	{ c = $k + 0; if (c < 0) c = -c; if (c > m) m = c } END { printf "%.4f", m }' "$1"; }
# the first step at which the duty is 0 for good after the lock (the cut-off)
cutoff() { awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "duty") d = i; if ($i == "t_s") t = i }; next }
	$t + 0 > 0.3 && $d + 0 == 0 && !c { c = $t } $d + 0 != 0 { c = 0 } END { print c }' "$1"; }
ph=$(peak "$out/host/locked-rotor/trace.csv")
pp=$(peak "$out/pil/locked-rotor/trace.csv")
check "the same peak current, float32 on the target against double on the host ($pp A, $ph A)" \
	awk -v a="$pp" -v b="$ph" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 0 && d < 0.01 * b) }'
ch=$(cutoff "$out/host/locked-rotor/trace.csv")
cp=$(cutoff "$out/pil/locked-rotor/trace.csv")
check "the same cut-off time to a period ($cp s, $ch s)" \
	awk -v a="$cp" -v b="$ch" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 0 && d <= 0.0011) }'
finish
