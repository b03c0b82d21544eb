#!/bin/sh
# hilsim test on the shipped examples (each must pass against the reference
# ECU), a scenario that must fail, a malformed one, seeds, and record/replay.
# usage: test_cli_scenarios.sh HILSIM HILSIM_ECU SOURCE_DIR
set -u
hs=$1
ecu=$2
src=$3
. "$(dirname "$0")/lib.sh"

check "test --help" "$hs" test --help >/dev/null
"$hs" test --list >"$tmp/list"
for k in encoder_stuck encoder_drop encoder_noise encoder_glitch encoder_invert index_missing \
	pwm_ignored duty_stuck duty_saturate open_circuit resistance_scale battery_sag \
	friction_scale locked_rotor load_impulse reply_drop reply_delay reply_corrupt \
	reply_duplicate reply_reorder compute_delay rise_time settling_time overshoot \
	steady_state_error max_speed max_current overruns safe_state timeouts; do
	check "--list names $k" grep -q "$k" "$tmp/list"
done

timeout 120 "$hs" test -q --no-plot -o "$tmp/ex" --junit "$tmp/ex.xml" "$src"/examples/scenarios/*.ini >"$tmp/ex.txt"
check "every shipped example passes" test $? = 0
for s in step-load encoder-stuck packet-loss battery-sag locked-rotor forced-overrun two-axes; do
	check "example $s ran" grep -q "^PASS $s" "$tmp/ex.txt"
	check "example $s wrote its trace and summary" test -s "$tmp/ex/$s/trace.csv" -a -s "$tmp/ex/$s/summary.txt"
done
check "junit: no failures" grep -q 'failures="0" errors="0"' "$tmp/ex.xml"

timeout 60 "$hs" test -q -o "$tmp/f" --junit "$tmp/f.xml" "$src/tests/scenarios/fails-on-purpose.ini" >"$tmp/f.txt"
check "a failing assertion exits 1" test $? = 1
check "junit marks the failure" grep -q '<failure type="assertion" message="overshoot of the 0 -&gt; 3000 rpm step' "$tmp/f.xml"
check "junit keeps the passing one" grep -q 'name="current"' "$tmp/f.xml"
check "the plot is drawn" test -s "$tmp/f/fails-on-purpose/plot.png"

"$hs" test -q -o "$tmp/m" "$src/tests/scenarios/malformed.ini" 2>"$tmp/m.err" >/dev/null
check "a malformed scenario exits 2" test $? = 2
check "and names file, line and key" grep -q "malformed.ini:7: \[fault f\] duration_s = -0.1" "$tmp/m.err"

# names are data, never code: a quote in the name cannot reach a shell or
# gnuplot, and ../ cannot leave --out
mkdir -p "$tmp/cwd" "$tmp/o"
sed "s/^name = .*/name = x'; touch PWNED; echo '/" "$src/tests/scenarios/fails-on-purpose.ini" >"$tmp/cwd/q.ini"
(cd "$tmp/cwd" && "$hs" test -q -o "$tmp/o" q.ini >/dev/null 2>&1)
check "a quote in the name runs nothing" test ! -e "$tmp/cwd/PWNED" -a ! -e "$tmp/o/PWNED" -a ! -e PWNED
check "and the plot is still drawn" test -s "$tmp/o/x___touch_PWNED__echo__/plot.png"
sed "s|^name = .*|name = ../../escape|" "$src/tests/scenarios/fails-on-purpose.ini" >"$tmp/cwd/t.ini"
(cd "$tmp/cwd" && "$hs" test -q --no-plot -o "$tmp/o/deep" t.ini >/dev/null 2>&1)
check "../ in the name stays inside --out" test -s "$tmp/o/deep/_._.._escape/trace.csv" -a ! -e "$tmp/escape"
# without -o: a fresh folder in TMPDIR, said on stderr; nothing in the working directory
(cd "$tmp/cwd" && TMPDIR="$tmp/td" && mkdir -p "$TMPDIR" && export TMPDIR &&
	"$hs" test --no-plot "$src/examples/scenarios/step-load.ini" >"$tmp/def.out" 2>"$tmp/def.err")
check "without -o nothing is written to the working directory" test ! -e "$tmp/cwd/test-out"
check "and it says where it wrote" grep -q "writing to $tmp/td/hilsim-test-" "$tmp/def.err"
check "and wrote there" sh -c "ls '$tmp'/td/hilsim-test-*/step-load/trace.csv >/dev/null"

# a motor or link that cannot be had is a configuration error: exit 2, with the line
sed 's|^motor = .*|motor = ./no-such-motor.ini|' "$src/tests/scenarios/fails-on-purpose.ini" >"$tmp/cwd/m.ini"
"$hs" test -q --no-plot -o "$tmp/o" "$tmp/cwd/m.ini" >/dev/null 2>"$tmp/m2.err"
check "a scenario with a missing motor exits 2" test $? = 2
check "naming file, line and key" grep -q "m.ini:5: \[scenario\] motor = " "$tmp/m2.err"
sed 's|^period_us = .*|period_us = 1000\nlink = udp:10.0.0.1:1|' "$src/tests/scenarios/fails-on-purpose.ini" >"$tmp/cwd/l.ini"
"$hs" test -q --no-plot -o "$tmp/o" "$tmp/cwd/l.ini" >/dev/null 2>"$tmp/l.err"
check "a scenario whose link cannot open exits 2" test $? = 2
check "naming file, line and key" grep -q "l.ini:7: \[scenario\] link = udp:10.0.0.1:1" "$tmp/l.err"

# a compute delay longer than the period ends (bounded catch-up), and says what slipped
timeout 60 "$hs" test -q --no-plot -o "$tmp/cd" "$src/tests/scenarios/compute-delay-over-period.ini" >/dev/null
check "a compute delay over the period still ends" test $? = 0
check "and the summary counts the steps given up" grep -q "late steps given up [1-9]" "$tmp/cd/compute-delay-over-period/summary.txt"

# [ecu] kind = builtin: the reference ECU in process, no sockets: every lockstep example
# gives the same trace, byte for byte, as hilsim-ecu over lockstep UDP
mkdir -p "$tmp/bi"
for s in step-load encoder-stuck packet-loss battery-sag locked-rotor two-axes; do
	sed 's/^kind = reference/kind = builtin/' "$src/examples/scenarios/$s.ini" >"$tmp/bi/$s.ini"
done
"$hs" test -q --no-plot -o "$tmp/bio" "$tmp"/bi/*.ini >"$tmp/bi.txt"
check "every example passes with kind = builtin" test $? = 0
for s in step-load encoder-stuck packet-loss battery-sag locked-rotor two-axes; do
	check "builtin $s: the same trace as over lockstep UDP" cmp -s "$tmp/ex/$s/trace.csv" "$tmp/bio/$s/trace.csv"
done
sed 's/^kind = reference/kind = builtin/' "$src/examples/scenarios/forced-overrun.ini" >"$tmp/bi-rt.ini"
"$hs" test -q --no-plot -o "$tmp/bio" "$tmp/bi-rt.ini" >/dev/null 2>"$tmp/bi-rt.err"
check "kind = builtin in real time is refused (exit 2)" test $? = 2
check "saying why" grep -q "builtin runs in lockstep only" "$tmp/bi-rt.err"

# --set NAME=VALUE and --seed: overrides by dotted name, checked as strictly as the file
"$hs" test -q --no-plot -o "$tmp/set" --set fault.stuck.at_s=0.6 "$src/examples/scenarios/encoder-stuck.ini" >/dev/null
check "--set fault.stuck.at_s=0.6 passes" test $? = 0
check "and moved the fault" grep -q "fault stuck (encoder_stuck) on axis 0 at 0.6 s" "$tmp/set/encoder-stuck/summary.txt"
"$hs" test -q --no-plot -o "$tmp/set" --set scenario.bogus=1 "$src/examples/scenarios/encoder-stuck.ini" >/dev/null 2>"$tmp/set.err"
check "--set of an unknown key exits 2" test $? = 2
check "naming it" grep -q -- "--set: \[scenario\] bogus = 1: unknown key" "$tmp/set.err"
"$hs" test -q --no-plot -o "$tmp/set" --set motor.R_ohm=-1 "$src/examples/scenarios/encoder-stuck.ini" >/dev/null 2>"$tmp/set.err"
check "--set motor.R_ohm=-1 exits 2 naming the override" grep -q -- "--set motor.R_ohm: R_ohm = -1" "$tmp/set.err"
"$hs" test -q --no-plot -o "$tmp/set" --set motor.R_ohm=2.7 "$src/examples/scenarios/step-load.ini" >/dev/null
check "a motor tolerance (--set motor.R_ohm=2.7) runs" test $? = 0
check "and changes the run" sh -c "! cmp -s '$tmp/set/step-load/trace.csv' '$tmp/ex/step-load/trace.csv'"
"$hs" test -q --no-plot -o "$tmp/seed" --seed 99 "$src/examples/scenarios/packet-loss.ini" >/dev/null
check "--seed 99 is scenario.seed = 99" grep -q "seed 99$" "$tmp/seed/packet-loss/summary.txt"

# seeds: packet-loss twice with its seed, once with another
sed 's/^seed = .*/seed = 99/' "$src/examples/scenarios/packet-loss.ini" >"$tmp/pl99.ini"
sed -i 's/^name = .*/name = packet-loss-99/' "$tmp/pl99.ini"
"$hs" test -q --no-plot -o "$tmp/s1" "$src/examples/scenarios/packet-loss.ini" >/dev/null
"$hs" test -q --no-plot -o "$tmp/s2" "$src/examples/scenarios/packet-loss.ini" >/dev/null
"$hs" test -q --no-plot -o "$tmp/s3" "$tmp/pl99.ini" >/dev/null
check "same seed, identical traces" cmp -s "$tmp/s1/packet-loss/trace.csv" "$tmp/s2/packet-loss/trace.csv"
if cmp -s "$tmp/s1/packet-loss/trace.csv" "$tmp/s3/packet-loss-99/trace.csv"; then same=1; else same=0; fi
check "another seed, another trace" test $same = 0

# record in real time, replay offline: the same plant trace, byte for byte
record_session "" "" 0.5
# ... and with a power stage ([driver]: its keys ride in the record)
{
	printf '[motor]\nR_ohm = 8\nL_H = 0.6e-3\nKt_Nm_per_A = 0.0125\nKe_V_s_per_rad = 0.0125\n'
	printf 'Vbat_V = 12\nJ_kg_m2 = 1.2e-6\ntau_coulomb_Nm = 2e-4\n[encoder]\ncpr = 512\n'
	printf '[driver]\ndrive = sign-magnitude\nzero_duty = coast\npwm_hz = 20000\n'
	printf 'dead_time_s = 1e-6\nV_diode_V = 0.7\ncurrent_limit_A = 0.5\nresolve = switching\n'
	printf 'sample_point = 0.5\n'
} >"$tmp/drv.ini"
record_session 2 " with a power stage" 0.5 --motor "$tmp/drv.ini"
check "the record carries the [driver] keys" grep -q "^#! resolve=0x1p+0$" "$tmp/rec2.txt"
sed 's/^#! R_ohm=.*/#! R_ohm=banana/' "$tmp/rec.txt" >"$tmp/bad.txt"
"$hs" replay "$tmp/bad.txt" 2>"$tmp/bad.err" >/dev/null
check "a damaged record exits 2" test $? = 2
check "naming the line and key" grep -q "bad.txt:[0-9]*: R_ohm = 'banana': not a finite number" "$tmp/bad.err"
check "the record ends with a CRC-32" grep -q '^end,[0-9]*,0,[0-9a-f]\{8\}$' "$tmp/rec.txt"
# every single-byte change of the record is refused (exit 2), never replayed
# into another trace: 150 bytes spread over the file, each xor-ed with 1..150
size=$(wc -c <"$tmp/rec.txt")
refused=0 other=0
for k in $(seq 1 150); do
	off=$(((k * 7919) % size))
	cp "$tmp/rec.txt" "$tmp/flip.txt"
	byte=$(od -An -tu1 -j $off -N1 "$tmp/rec.txt" | tr -d ' ')
	printf "$(printf '\\%03o' $((byte ^ k)))" | dd of="$tmp/flip.txt" bs=1 seek=$off conv=notrunc 2>/dev/null
	"$hs" replay -q --trace "$tmp/flip.csv" "$tmp/flip.txt" 2>/dev/null
	rc=$?
	if [ $rc = 2 ]; then refused=$((refused + 1));
	elif [ $rc = 0 ] && cmp -s "$tmp/flip.csv" "$tmp/replayed.csv"; then refused=$((refused + 1));
	else other=$((other + 1)); fi
done
check "150 single-byte changes: all refused (refused $refused, other $other)" test $other = 0
# a version 1 record (no CRC) is still read, and replays the same
sed 's/^#! version=2$/#! version=1/; s/^\(end,[0-9]*,[0-9]*\),[0-9a-f]*$/\1/' "$tmp/rec.txt" >"$tmp/v1.txt"
"$hs" replay -q --trace "$tmp/v1.csv" "$tmp/v1.txt"
check "a version 1 record still replays" test $? = 0
check "to the same trace" cmp -s "$tmp/v1.csv" "$tmp/live.csv"
for bad in 'end,-1,0' 'end,99999999999999,0' 'end,5,0x'; do
	sed "s/^end,.*/$bad/" "$tmp/v1.txt" >"$tmp/e.txt"
	timeout 10 "$hs" replay -q --trace /dev/null "$tmp/e.txt" 2>/dev/null
	check "end line '$bad' exits 2 at once" test $? = 2
done
{ cat "$tmp/v1.txt"; echo "7,0,1,0x1p-1"; } >"$tmp/after.txt"
"$hs" replay -q --trace /dev/null "$tmp/after.txt" 2>"$tmp/after.err"
check "a command after the end line is refused" grep -q "after the end line" "$tmp/after.err"
"$hs" replay -q --trace /dev/null "$tmp" 2>"$tmp/dir.err"
check "a folder as the record says so" grep -q "is a directory" "$tmp/dir.err"

# --- the totals count scenarios and assertions apart, configuration errors as such ---
printf '[scenario]\nname = bad\nduration_s = -1\n' >"$tmp/bad.ini"
"$hs" test -q --no-plot -o "$tmp/tot" "$src/examples/scenarios/step-load.ini" \
	"$src/tests/scenarios/fails-on-purpose.ini" "$tmp/bad.ini" >"$tmp/tot.out" 2>&1
rc=$?
check "a file that does not load makes the exit 2 (got $rc)" test $rc = 2
# step-load has 6 assertions and passes; fails-on-purpose passes 1 of its 2
check "the totals: 2 scenarios, 1 passed, 1 failed; 7 and 1 assertions; 1 not run ($(tail -1 "$tmp/tot.out"))" \
	grep -q "^hilsim test: 2 scenarios: 1 passed, 1 failed; assertions: 7 passed, 1 failed; 1 not run: configuration error above" "$tmp/tot.out"

# --- a failing scenario in real time on a host that lost time: inconclusive ---
# (the file's hot gains overshoot, so it fails in lockstep; in real time,
# with both CPUs taken for 0.5 s by SCHED_FIFO 99 spinners that stop
# themselves, the engine misses hundreds of cycles: the host's fault)
sed 's/^mode = lockstep/mode = realtime/; s/^duration_s = .*/duration_s = 1.5/' \
	"$src/tests/scenarios/fails-on-purpose.ini" >"$tmp/rt-fail.ini"
spin='import time
t = time.monotonic() + 0.5
while time.monotonic() < t:
    pass'
(
	# once the run is under way (its trace has rows), whatever the start-up took
	for _ in $(seq 1 200); do
		[ "$(wc -l <"$tmp/inc/fails-on-purpose/trace.csv" 2>/dev/null || echo 0)" -gt 50 ] && break
		sleep 0.05
	done
	for c in 0 1; do taskset -c $c chrt -f 99 /usr/bin/python3 -c "$spin" & done
	wait
) &
hog=$!
"$hs" test -q --no-plot --junit "$tmp/inc.xml" -o "$tmp/inc" "$tmp/rt-fail.ini" >"$tmp/inc.out" 2>&1
rc=$?
wait $hog
sum=$tmp/inc/fails-on-purpose/summary.txt
check "hilsim test exits 3 (inconclusive) when a run fails on a host that lost time (got $rc)" test $rc = 3
check "summary.txt: verdict INCONCLUSIVE (host)" grep -q "^verdict: INCONCLUSIVE" "$sum"
check "and a host timing line naming the missed cycles ($(grep '^host timing' "$sum"))" \
	grep -q "^host timing: NOT kept.*missed cycle" "$sum"
check "the console line says inconclusive, not FAIL" grep -q "^INCONCLUSIVE (host) fails-on-purpose" "$tmp/inc.out"
check "JUnit: an error of type host-timing with the counters, no failure" /usr/bin/python3 -c "
import sys, xml.etree.ElementTree as E
r = E.parse('$tmp/inc.xml').getroot()
errs = r.findall('.//error'); fails = r.findall('.//failure')
sys.exit(not (errs and not fails and all(e.get('type') == 'host-timing' and 'missed' in e.get('message', '') for e in errs)))"

finish
