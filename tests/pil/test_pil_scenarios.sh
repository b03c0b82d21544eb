#!/bin/sh
# Every shipped scenario (but locked-rotor: test_pil_locked_rotor.sh)
# against the firmware in QEMU: in lockstep (virtual time), or free-run and
# time-scaled for a scenario in real time or with faults that keep replies
# from their steps (packet-loss). A free run the host did not
# keep time for is inconclusive (hilsim test exits 3): it is run again, up
# to twice; still inconclusive, the test fails naming the host's counters
# (summary.txt's "host timing" line). A failure is a failure at once.
# usage: test_pil_scenarios.sh HILSIM OUT_DIR SCENARIO...
set -u
hs=$1
out=$2
shift 2
try=1
while :; do
	"$hs" test -q --no-plot -o "$out/try$try" --set ecu.kind=pil "$@"
	rc=$?
	[ $rc = 3 ] || break
	# the inconclusive ones only, again
	set --
	for s in "$out/try$try"/*/summary.txt; do
		if grep -q '^verdict: INCONCLUSIVE' "$s"; then
			echo "inconclusive on try $try: $(sed -n 's/^host timing: //p' "$s")"
			set -- "$@" "$(sed -n '1s/^scenario [^ ]* (\(.*\)), .*/\1/p' "$s")"
		fi
	done
	[ $try -lt 3 ] || break
	try=$((try + 1))
done
case $rc in
0) echo "ok: every scenario passed on the firmware (try $try)" ;;
3)
	echo "FAIL: still inconclusive after $try tries: the host did not keep time for:"
	grep -h '^host timing: NOT' "$out/try$try"/*/summary.txt
	exit 1
	;;
*) exit "$rc" ;;
esac
