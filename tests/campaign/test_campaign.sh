#!/bin/sh
# hilsim campaign against its real engines: the local pool, GNU parallel and
# a one-node Slurm cluster (scripts/slurm-local.sh). Without parallel or
# Slurm this fails; it never skips (scripts/install-deps.sh installs them).
# usage: test_campaign.sh HILSIM MISBEHAVE_PLUGIN SOURCE_DIR
set -u
hs=$1
plugin=$2
src=$3
. "$src/tests/cli/lib.sh"
scn=$src/examples/scenarios
py=/usr/bin/python3
strip() { grep -v '"seconds"' "$1"; } # a result without its wall time

# --- expand ---
plan=$src/examples/campaigns/stuck-timing.ini
"$hs" campaign expand "$plan" >"$tmp/a.tsv"
"$hs" campaign expand "$plan" >"$tmp/b.tsv"
check "expand: 7 fault times x 4 draws = 28 runs" test "$(wc -l <"$tmp/a.tsv")" = 28
check "expand is deterministic" cmp -s "$tmp/a.tsv" "$tmp/b.tsv"
check "the grid's values, 0.2 to 0.8 inclusive" sh -c "cut -f5 '$tmp/a.tsv' | sort -u | tr '\n' ' ' | grep -qx 'fault.stuck.at_s=0.2 fault.stuck.at_s=0.3 fault.stuck.at_s=0.4 fault.stuck.at_s=0.5 fault.stuck.at_s=0.6 fault.stuck.at_s=0.7 fault.stuck.at_s=0.8 '"
check "four distinct R factors per fault time" test "$(awk -F'\t' '$5 == "fault.stuck.at_s=0.5" { print $6 }' "$tmp/a.tsv" | sort -u | wc -l)" = 4
"$hs" campaign expand /no/plan.ini >/dev/null 2>"$tmp/e.err"
check "a missing plan is a usage error naming it" grep -q "/no/plan.ini" "$tmp/e.err"

# --- run, local, and the same runs reordered ---
"$hs" campaign run -q -j 2 -o "$tmp/local" "$plan" >"$tmp/local.out"
check "run: all 28 pass, exit 0" test $? = 0
check "each run has its result and JUnit" test -s "$tmp/local/28/result.json" -a -s "$tmp/local/28/junit.xml"
head -3 "$tmp/a.tsv" >"$tmp/other.tsv"
"$hs" campaign run -q -o "$tmp/local" "$tmp/other.tsv" >/dev/null 2>"$tmp/other.err"
check "another campaign into the same folder is refused (exit 2)" test $? = 2
check "and says so" grep -q "holds another campaign's runs.tsv" "$tmp/other.err"
sort -r "$tmp/a.tsv" >"$tmp/reversed.tsv"
"$hs" campaign run -q -j 2 -o "$tmp/rev" "$tmp/reversed.tsv" >/dev/null
same=0
for id in 1 9 17 28; do strip "$tmp/local/$id/result.json" >"$tmp/x"; strip "$tmp/rev/$id/result.json" >"$tmp/y"; cmp -s "$tmp/x" "$tmp/y" && same=$((same + 1)); done
check "a reordered manifest gives each run the same seed and result" test $same = 4
# the merged JUnit through an independent reader
check "the merged JUnit reads with junitparser: 28 cases, none failed" $py -c "
import junitparser, sys
x = junitparser.JUnitXml.fromfile('$tmp/local/report/junit.xml')
cases = [c for s in x for c in s]
sys.exit(not (len(cases) == 28 and all(c.is_passed for c in cases)))"
check "the report has Wilson intervals per fault time" grep -q "| 0.5 | 4 / 4 | 100.0 % | 51.0 to 100.0 % |" "$tmp/local/report/summary.md"

# --- resume re-runs a damaged result, and says so ---
cp -r "$tmp/local" "$tmp/dmg"
head -c 40 "$tmp/local/3/result.json" >"$tmp/dmg/3/result.json" # truncated
: >"$tmp/dmg/4/result.json"                                     # empty
head -c 300 /dev/urandom >"$tmp/dmg/5/result.json"              # random
cp "$tmp/local/1/result.json" "$tmp/dmg/6/result.json"          # another run's
sed 's/"status": "pass"/"status": "maybe"/' "$tmp/local/7/result.json" >"$tmp/dmg/7/result.json"
"$hs" campaign run -q -j 2 -o "$tmp/dmg" "$plan" >/dev/null 2>"$tmp/dmg.err"
check "damaged results: the campaign completes (exit 0)" test $? = 0
check "each of the 5 is said damaged ($(grep -c 'is damaged' "$tmp/dmg.err"))" test "$(grep -c 'is damaged' "$tmp/dmg.err")" = 5
check "and run again: 23 done before, 5 to run" grep -q "23 done before, 5 to run" "$tmp/dmg.err"
same=0
for id in 3 4 5 6 7; do strip "$tmp/local/$id/result.json" >"$tmp/x"; strip "$tmp/dmg/$id/result.json" >"$tmp/y"; cmp -s "$tmp/x" "$tmp/y" && same=$((same + 1)); done
check "the 5 new results are the runs' own ($same of 5 as the first campaign's)" test $same = 5
check "a damaged one is kept aside" test -s "$tmp/dmg/5/result.json.damaged"

# --- inconclusive (host): counted apart, out of the rates, run again on asking ---
cp -r "$tmp/local" "$tmp/inc"
for id in 3 11; do
	$py -c "
import json, sys
p = sys.argv[1]
r = json.load(open(p))
r['status'] = 'inconclusive'
r['error'] = 'inconclusive (host): the host did not keep time (5 overruns); 1 assertions failed on it'
json.dump(r, open(p, 'w'))" "$tmp/inc/$id/result.json"
done
"$hs" campaign report "$tmp/inc" >"$tmp/inc.out"
check "a report with inconclusive runs and no failure exits 3" test $? = 3
check "it counts them apart" grep -q "26 passed, 0 failed, 2 inconclusive (host)" "$tmp/inc.out"
check "the rate leaves them out: 26 / 26" grep -q "| all | 26 / 26 | 100.0 % |" "$tmp/inc/report/summary.md"
check "the summary says why they are left out" grep -q "left out of every rate" "$tmp/inc/report/summary.md"
check "the merged JUnit has them as errors of type host-timing, naming the counters" $py -c "
import xml.etree.ElementTree as ET, sys
errs = [e for e in ET.parse('$tmp/inc/report/junit.xml').iter('error')]
sys.exit(not (len(errs) == 2 and all(e.get('type') == 'host-timing' and '5 overruns' in e.get('message') for e in errs)))"
"$hs" campaign run -q -o "$tmp/inc" "$plan" >/dev/null 2>"$tmp/inc.err"
check "without --rerun they stay as they are (exit 3)" test $? = 3
"$hs" campaign run -q -o "$tmp/inc" --rerun inconclusive "$plan" >/dev/null 2>"$tmp/inc2.err"
check "--rerun inconclusive runs the 2 again and they pass (exit 0)" test $? = 0
check "and says so, naming the host's counters" test "$(grep -c 'inconclusive (host: inconclusive (host): the host did not keep time (5 overruns)' "$tmp/inc2.err")" = 2
check "the new results are the runs' own" sh -c "strip() { grep -v '\"seconds\"' \"\$1\"; }; strip '$tmp/local/3/result.json' >'$tmp/x3'; strip '$tmp/inc/3/result.json' >'$tmp/y3'; cmp -s '$tmp/x3' '$tmp/y3'"
check "the old one is kept aside" test -s "$tmp/inc/11/result.json.inconclusive"
"$hs" campaign run -q -o "$tmp/inc" --rerun failed "$plan" >/dev/null 2>"$tmp/inc3.err"
check "--rerun of another kind is a usage error naming it" sh -c "test $? = 2 && grep -q \"'failed'\" '$tmp/inc3.err'"

# --- run ids: a duplicate, an overflow, a sign are refused, naming the line ---
printf '1\t%s\t5\n2\t%s\t6\n1\t%s\t7\n' "$scn/step-load.ini" "$scn/step-load.ini" "$scn/step-load.ini" >"$tmp/dup.tsv"
"$hs" campaign run -q -o "$tmp/dup" "$tmp/dup.tsv" >/dev/null 2>"$tmp/dup.err"
check "a duplicate run id: exit 2" test $? = 2
check "naming both lines ($(cat "$tmp/dup.err"))" grep -q "dup.tsv:3: run id 1 again (line 1 has it)" "$tmp/dup.err"
for id in 99999999999999999999999 +3 " 4"; do
	printf '%s\t%s\t5\n' "$id" "$scn/step-load.ini" >"$tmp/id.tsv"
	"$hs" campaign run -q -o "$tmp/id" "$tmp/id.tsv" >/dev/null 2>"$tmp/id.err"
	check "run id '$id' refused: exit 2 ($(cat "$tmp/id.err"))" test $? = 2
	check "run id '$id': no folder made for it" test ! -e "$tmp/id/18446744073709551615" -a ! -e "$tmp/id/3" -a ! -e "$tmp/id/4"
done

# --- resume after SIGTERM: none done twice, none lost ---
slow=$tmp/slow.ini
sed 's/^ecu.kind = builtin$/ecu.kind = reference/' "$plan" >"$slow"
sed -i "s|^scenarios = .*|scenarios = $scn/encoder-stuck.ini|" "$slow"
"$hs" campaign run -q -j 2 -o "$tmp/resume" "$slow" >/dev/null 2>"$tmp/resume1.err" &
pid=$!
for _ in $(seq 1 200); do [ "$(ls "$tmp"/resume/*/result.json 2>/dev/null | wc -l)" -ge 4 ] && break; sleep 0.05; done
kill -TERM $pid
wait $pid
rc=$?
before=$(ls "$tmp"/resume/*/result.json | wc -l)
check "SIGTERM mid-campaign: exit 1, some runs done ($before)" test $rc = 1 -a "$before" -gt 0 -a "$before" -lt 28
ls -l --time-style=+%s.%N "$tmp"/resume/*/result.json | awk '{ print $6, $7 }' | sort >"$tmp/mtimes1"
"$hs" campaign run -q -j 2 -o "$tmp/resume" "$slow" >/dev/null 2>"$tmp/resume2.err"
check "the second run completes the campaign" test $? = 0 -a "$(ls "$tmp"/resume/*/result.json | wc -l)" = 28
ls -l --time-style=+%s.%N "$tmp"/resume/*/result.json | awk '{ print $6, $7 }' | sort >"$tmp/mtimes2"
check "no run done twice: the first $before results untouched" sh -c "comm -23 '$tmp/mtimes1' '$tmp/mtimes2' | grep -q . && exit 1 || exit 0"
check "it said how many were done before" grep -q "$before done before" "$tmp/resume2.err"

# --- a failing run, a crash and a timeout ---
bad=$tmp/bad.ini
cat >"$bad" <<PLAN
[campaign]
seed = 1
scenarios = $scn/step-load.ini
[grid]
ecu.kind = plugin
ecu.plugin = $plugin
ecu.args = --crash-at 100, --hang-at 100, --rpm 1
PLAN
"$hs" campaign run -q -j 2 --timeout 3 -o "$tmp/bad" "$bad" >"$tmp/bad.out" 2>&1
check "runs that fail: exit 1" test $? = 1
check "the crash is a result" grep -q '"status": "crash"' "$tmp/bad/1/result.json"
# SIGSEGV; under ASan (abort_on_error) its handler turns it into SIGABRT
check "with the signal named" grep -q "crashed: signal [0-9]* (" "$tmp/bad/1/result.json"
check "the hang is a timeout" grep -q '"status": "timeout"' "$tmp/bad/2/result.json"
check "the plugin's duty 0.3 fails the assertions" grep -q '"status": "fail"' "$tmp/bad/3/result.json"
check "the report lists each failing run with its command" test "$(grep -c '^  `hilsim test --seed' "$tmp/bad/report/summary.md")" = 3
check "the merged JUnit: 2 errors, 1 failure" $py -c "
import junitparser, sys
x = junitparser.JUnitXml.fromfile('$tmp/bad/report/junit.xml')
r = [type(c.result[0]).__name__ for s in x for c in s]
sys.exit(not (sorted(r) == ['Error', 'Error', 'Failure']))"

# --- the three engines give the same results and the same report ---
grid40=$tmp/grid40.ini
sed 's/^fault.stuck.at_s = .*/fault.stuck.at_s = 0.2:0.05:0.65/' "$plan" >"$grid40"
sed -i "s|^scenarios = .*|scenarios = $scn/encoder-stuck.ini|" "$grid40"
"$hs" campaign run -q -j 2 -o "$tmp/e-local" "$grid40" >/dev/null
check "40 runs, local" test "$(ls "$tmp"/e-local/*/result.json | wc -l)" = 40
"$hs" campaign run -q -j 2 --engine parallel -o "$tmp/e-parallel" "$grid40" >/dev/null
check "GNU parallel ran them (its joblog)" test -s "$tmp/e-parallel/parallel.joblog"
sh "$src/scripts/slurm-local.sh" start >"$tmp/slurm.out" 2>&1
check "a one-node Slurm cluster ($(tail -1 "$tmp/slurm.out"))" test $? = 0
SLURM_CONF=$(sh "$src/scripts/slurm-local.sh" conf)
[ -e "$SLURM_CONF" ] && export SLURM_CONF
"$hs" campaign run -q -j 2 --engine slurm --slurm-chunk 8 -o "$tmp/e-slurm" "$grid40" >/dev/null
check "Slurm ran them: 5 array tasks of 8" test "$(ls "$tmp"/e-slurm/slurm/*.out | wc -l)" = 5

# --- hostile folder names through the three engines (no shell, no sbatch
# pattern, no gnuplot command reads them) ---
. "$src/tests/cli/names.sh"
sed -n '1p;5p' "$tmp/a.tsv" >"$tmp/two.tsv" # faults at 0.2 and 0.3 s: the report plots them
for e in local parallel slurm; do
	mkdir -p "$tmp/names-$e"
	k=0
	for dir in "$hostile1" "$hostile2" "$hostile3"; do
		k=$((k + 1))
		(cd "$tmp" && "$hs" campaign run -q -j 2 --engine $e --slurm-chunk 1 \
			-o "$tmp/names-$e/$dir" "$tmp/two.tsv") >"$tmp/names.out" 2>&1
		check "$e, hostile name $k: exit 0, both runs done ($(tail -1 "$tmp/names.out"))" \
			test $? = 0 -a -s "$tmp/names-$e/$dir/1/result.json" -a -s "$tmp/names-$e/$dir/5/result.json"
		check "$e, hostile name $k: the report's plot" \
			test -s "$tmp/names-$e/$dir/report/pass-fault.stuck.at_s.dat.png"
	done
done
check "no command in a name ran" sh -c "! find '$tmp' -name 'pwned*' | grep -q ."
sh "$src/scripts/slurm-local.sh" stop
for e in parallel slurm; do
	diff=0
	for id in $(seq 1 40); do
		strip "$tmp/e-local/$id/result.json" >"$tmp/x"
		strip "$tmp/e-$e/$id/result.json" >"$tmp/y" 2>/dev/null
		cmp -s "$tmp/x" "$tmp/y" || diff=$((diff + 1))
	done
	check "$e: the 40 results as the local engine's ($diff differ)" test $diff = 0
	tail -n +2 "$tmp/e-local/report/summary.md" >"$tmp/x"
	tail -n +2 "$tmp/e-$e/report/summary.md" >"$tmp/y"
	check "$e: the same report" cmp -s "$tmp/x" "$tmp/y"
done
finish
