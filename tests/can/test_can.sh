#!/bin/sh
# CAN on a real kernel CAN stack: runs inside User-Mode Linux
# (scripts/uml-can.sh boots it once for all of these), on vcan0.
#   1. closed loop, lockstep: hilsim run + hilsim-ecu --lockstep over CAN,
#      one command per 1 ms step; the step response within the demo's bounds
#      and the same over CAN FD (29-bit ids, 64-byte frames)
#   2. closed loop, free-run: the same, paced by the engine; figures and
#      candump's frame timing reported, asserted loosely (UML is no
#      real-time kernel: its round trips take about a millisecond)
#   3. an independent peer (Python's AF_CAN, python3-canmatrix, its own
#      CRC-8) checks hilsim's frames byte for byte and sends malformed
#      frames that must be counted
#   4. the CAN scenarios (examples/can/scenarios): every E2E and CAN fault
#   5. hilsim demo --link can:vcan0
# usage (host): scripts/uml-can.sh sh tests/can/test_can.sh BUILD
set -u
build=$1
src=$(cd "$(dirname "$0")/../.." && pwd)
. "$src/tests/cli/lib.sh"
hs=$build/hilsim
ecu=$build/hilsim-ecu
py=/usr/bin/python3
D="--dbc $src/examples/can/motor.dbc --map $src/examples/can/motor-map.ini"
metrics="$py $src/tests/can/step_metrics.py"
field() { $py -c "import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])" "$1" "$2"; }

# 0. the interface must exist and be up; hilsim says what to run
ip link set vcan1 down
$hs run --link can:vcan1 $D -T 0.1 2>"$tmp/down.err"
check "a down interface: exit 2 $(cat "$tmp/down.err")" test $? = 2
check "and the message says: ip link set vcan1 up" grep -q "ip link set vcan1 up" "$tmp/down.err"
$hs run --link can:nocan0 $D -T 0.1 2>"$tmp/none.err"
check "no such interface: exit 2, how to make one" grep -q "ip link add dev nocan0 type vcan" "$tmp/none.err"
ip link set vcan1 up

# 1. lockstep: plant time moves with the commands
$hs run --mode lockstep -q --link can:vcan0 $D --exit-after-idle 0.5 --trace "$tmp/ls.csv" \
	2>"$tmp/ls.err" &
srv=$!
sleep 1
$ecu -q --link can:vcan0 $D --lockstep --setpoint 0=0,0.2=3000 --duration 0.8 \
	2>"$tmp/ls-ecu.err"
check "hilsim-ecu over CAN (lockstep) exits 0 $(cat "$tmp/ls-ecu.err")" test $? = 0
wait $srv
check "hilsim run --link can:vcan0 --mode lockstep exits 0 $(tail -3 "$tmp/ls.err")" test $? = 0
m=$($metrics "$tmp/ls.csv" 0.2 0.75 3000)
echo "can lockstep step 0 -> 3000 rpm: $m"
# the demo's bounds: rise 20 ms, settle 50 ms, overshoot 5 %, end within 1 %
check "lockstep: rise $(field "$m" rise_ms) ms <= 20" $py -c "import sys; sys.exit(not $(field "$m" rise_ms) <= 20)"
check "lockstep: settling $(field "$m" settle_ms) ms <= 50" $py -c "import sys; sys.exit(not $(field "$m" settle_ms) <= 50)"
check "lockstep: overshoot $(field "$m" overshoot_pct) % <= 5" $py -c "import sys; sys.exit(not $(field "$m" overshoot_pct) <= 5)"
check "lockstep: final error $(field "$m" final_err_pct) % <= 1" $py -c "import sys; sys.exit(not $(field "$m" final_err_pct) <= 1)"

# 1b. the same over CAN FD: 29-bit ids, 64-byte frames, a 64-bit Motorola counter
F="--dbc $src/tests/can/fd.dbc --map $src/tests/can/fd-map.ini"
candump -L vcan0 >"$tmp/fd-dump.log" 2>/dev/null &
dump=$!
$hs run --mode lockstep -q --link can:vcan0 $F --exit-after-idle 0.5 --trace "$tmp/fd.csv" \
	2>"$tmp/fd.err" &
srv=$!
sleep 1
$ecu -q --link can:vcan0 $F --lockstep --setpoint 0=0,0.1=3000 --duration 0.4 \
	2>"$tmp/fd-ecu.err"
check "hilsim-ecu over CAN FD exits 0 $(cat "$tmp/fd-ecu.err")" test $? = 0
wait $srv
check "hilsim run over CAN FD exits 0 $(tail -3 "$tmp/fd.err")" test $? = 0
kill $dump 2>/dev/null
# candump -L writes an FD frame as ID##F DATA, F its flags in hex: bit 0 is
# CANFD_BRS (bit 2, CANFD_FDF, is the kernel's own mark of an FD frame)
check "CAN FD: every frame switches bit rate (BRS), hilsim's and the ECU's ($(grep -c '##' "$tmp/fd-dump.log") FD frames, $(grep -c '##[02468ACE]' "$tmp/fd-dump.log") without)" \
	sh -c "grep -q ' 00000200##[13579BDF]' '$tmp/fd-dump.log' && grep -q ' 00000210##[13579BDF]' '$tmp/fd-dump.log' && ! grep -q '##[02468ACE]' '$tmp/fd-dump.log'"
m=$($metrics "$tmp/fd.csv" 0.1 0.38 3000)
echo "can FD lockstep step 0 -> 3000 rpm: $m"
check "CAN FD: settling $(field "$m" settle_ms) ms <= 50, final error $(field "$m" final_err_pct) % <= 1" \
	$py -c "import sys; sys.exit(not ($(field "$m" settle_ms) <= 50 and $(field "$m" final_err_pct) <= 1))"

# 1c. lockstep with the counts frame slower than the command (5 ms against
# 1 ms): the ECU waits only for the steps that bring one (it waited its
# whole timeout on each of the others)
sed 's/^; period_ms from.*/period_ms = 5/' "$src/examples/can/motor-map.ini" >"$tmp/slow-map.ini"
S="--dbc $src/examples/can/motor.dbc --map $tmp/slow-map.ini"
$hs run --mode lockstep -q --link can:vcan0 $S --exit-after-idle 0.5 2>"$tmp/slow.err" &
srv=$!
sleep 1
timeout 60 $ecu --link can:vcan0 $S --lockstep --setpoint 0=0,0.1=1000 --duration 0.3 \
	2>"$tmp/slow-ecu.err"
check "lockstep, counts every 5 commands: hilsim-ecu ends, exit 0 ($(tail -1 "$tmp/slow-ecu.err"))" test $? = 0
check "and took 61 counts frames: after the first command, then every fifth" \
	grep -q " 61 counts frames" "$tmp/slow-ecu.err"
wait $srv

# 2. free-run: hilsim paces; candump timestamps its frames. In real time
# UML's stalls reach the loop, the more so on a loaded host: what load
# cannot break is judged always (both exit 0, no frame refused, no E2E
# error, the loop closed); whether it holds 3000 rpm is judged when the
# host kept time, and a run that lost it is tried again, twice at most,
# then the hold is reported with the counters that say why it is not
# judged
json_num() { sed -n "s/.*\"$2\": \([-0-9.e+]*\).*/\1/p" "$1" | head -1; }
for try in 1 2 3; do
	$hs run -q --link can:vcan0 $D -T 1.6 --watchdog 0 --trace "$tmp/fr.csv" \
		--summary-json "$tmp/fr.json" 2>"$tmp/fr.err" &
	srv=$!
	timeout 10 candump -n 1 vcan0 >/dev/null # hilsim is up once its first frame is on the bus
	candump -L vcan0,110:7FF >"$tmp/candump.log" 2>/dev/null &
	dump=$!
	$ecu -q --link can:vcan0 $D --setpoint 0=0,0.2=3000 --duration 0.8 2>"$tmp/fr-ecu.err"
	ecu_rc=$?
	kill $dump 2>/dev/null
	wait $srv
	srv_rc=$?
	m=$($metrics "$tmp/fr.csv" 0.2 0.75 3000)
	echo "can free-run step 0 -> 3000 rpm (try $try): $m"
	# loose: the ECU (its own clock) starts some time after hilsim, so the
	# step's window in plant time is not known: the check is that the loop
	# gets there and holds, some 100 ms within 5 % of 3000 rpm
	hold=$($py -c '
import csv, math, sys
rows = [(float(r["t_s"]), float(r["omega_rad_s"]) * 60 / (2 * math.pi))
        for r in csv.DictReader(open(sys.argv[1])) if r.get("axis", "0") == "0"]
best = run = 0.0
for (t0, w0), (t1, w1) in zip(rows, rows[1:]):
    run = run + (t1 - t0) if abs(w1 - 3000) <= 150 else 0.0
    best = max(best, run)
print("%.0f" % (best * 1e3))' "$tmp/fr.csv")
	host="$(json_num "$tmp/fr.json" overruns) overruns, $(json_num "$tmp/fr.json" missed) missed cycles, $(json_num "$tmp/fr.json" timeouts) command timeouts"
	kept=false
	case $host in "0 overruns, 0 missed cycles, 0 command timeouts") kept=true ;; esac
	[ "$hold" -ge 100 ] || $kept && break
	echo "free-run try $try: held $hold ms on a host that lost time ($host): again"
done
check "hilsim-ecu over CAN (free-run) exits 0 $(cat "$tmp/fr-ecu.err")" test $ecu_rc = 0
check "hilsim run --link can:vcan0 (free-run) exits 0 $(tail -3 "$tmp/fr.err")" test $srv_rc = 0
check "free-run: no frame refused ($(json_num "$tmp/fr.json" rejected))" test "$(json_num "$tmp/fr.json" rejected)" = 0
check "free-run: the loop closed: commands taken ($(json_num "$tmp/fr.json" commands)) and the motor moved" \
	awk -v c="$(json_num "$tmp/fr.json" commands)" -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "omega_rad_s") k = i; next }
		$k > m { m = $k } END { exit !(c > 0 && m > 10) }' "$tmp/fr.csv"
if [ "$hold" -ge 100 ] || $kept; then
	check "free-run: holds 3000 rpm +- 5 % for at least 100 ms (longest: $hold ms, try $try; host: $host)" \
		test "$hold" -ge 100
else
	echo "free-run: the hold is not judged: the host lost time in all $try tries ($host; longest hold $hold ms)"
fi
timing=$($py -c '
import statistics, sys
t = [float(l.split()[0].strip("()")) for l in open(sys.argv[1]) if l.strip()]
d = sorted(b - a for a, b in zip(t, t[1:]))
if len(d) < 10: sys.exit("only %d frames" % len(t))
print("MotorCounts period: median %.3f ms, p99 jitter %.3f ms over %d frames" % (
    1e3 * statistics.median(d), 1e3 * (d[int(0.99 * len(d))] - statistics.median(d)), len(t)))
' "$tmp/candump.log")
check "candump saw hilsim's periodic frames: $timing" test -n "$timing"
echo "can free-run frame timing (candump): $timing"

# 3. the independent peer
$hs run --mode lockstep --link can:vcan0 $D --exit-after-idle 0.5 --trace "$tmp/peer.csv" \
	2>"$tmp/peer-run.err" &
srv=$!
sleep 1
$py "$src/tests/can/can_peer.py" "$src/examples/can/motor.dbc" >"$tmp/peer.json" 2>"$tmp/peer.err"
check "can_peer.py played the ECU $(tail -3 "$tmp/peer.err")" test $? = 0
wait $srv
out=$(cd "$src/tests/can" && $py check_peer.py "$tmp/peer.json" "$tmp/peer.csv" "$src/examples/can/motor.dbc" 2>&1)
check "hilsim's frames byte for byte against the DBC and the trace: $out" test $? = 0
echo "$out"
summary=$(cat "$tmp/peer-run.err")
for want in "unknown id 1," "wrong length 1," "remote 1," "E2E: crc 1, repeated 1," \
	"error frames 4 (bus-off 1, error-passive 1, lost arbitration 1, controller 1)"; do
	check "malformed input counted: '$want' in: $(grep rejected "$tmp/peer-run.err")" \
		sh -c "echo '$summary' | grep -q '$want'"
done
check "61 commands taken (60, then the one good one among the malformed)" \
	sh -c "echo '$summary' | grep -q 'can: 61 commands'"
# 4. the CAN scenarios: each E2E and CAN fault, and the reference ECU
# detecting it (its E2E supervision and receive timeout: the safe state)
$hs test --no-plot -o "$tmp/scn" "$src"/examples/can/scenarios/*.ini >"$tmp/scn.out" 2>&1
check "hilsim test examples/can/scenarios/*.ini: all pass $(grep -E 'FAIL|ERROR' "$tmp/scn.out")" \
	test $? = 0
grep -E "^(PASS|FAIL|ERROR)" "$tmp/scn.out"

# 5. the demo over CAN. In lockstep (virtual time) UML's stalls cannot
# touch it: every step within the bounds. In real time a step pushed out by
# a stall is the host's fault: inconclusive (exit 3) with the counters that
# show it, never a failure of the ECU (exit 1)
$hs demo --lockstep --link can:vcan0 --no-plot -o "$tmp/demo-ls" >"$tmp/demo-ls.out" 2>"$tmp/demo-ls.err"
rc=$?
check "hilsim demo --lockstep --link can:vcan0: every step within its bounds (exit $rc) $(tail -3 "$tmp/demo-ls.err")" \
	test $rc = 0
check "and it says lockstep" grep -q "lockstep, virtual time: no deadline to miss" "$tmp/demo-ls.out"
grep -A5 "step (rpm)" "$tmp/demo-ls.out"
$hs demo --link can:vcan0 --no-plot -o "$tmp/demo" >"$tmp/demo.out" 2>"$tmp/demo.err"
rc=$?
check "hilsim demo --link can:vcan0 in real time: pass, or inconclusive with the host's counters (exit $rc) $(tail -2 "$tmp/demo.err")" \
	test $rc = 0 -o $rc = 3
[ $rc = 3 ] && check "inconclusive names the counters" grep -q "INCONCLUSIVE (host): .* overruns, .* missed cycles" "$tmp/demo.err"
check "and printed its step table" grep -q "3000 -> 6000" "$tmp/demo.out"
grep -A5 "step (rpm)" "$tmp/demo.out"

# 6. the lockstep session over CAN, byte for byte as tests/golden/baseline-can.txt
check "the CAN lockstep session's outputs are the baseline's (tests/golden)" \
	sh "$src/tests/golden/check.sh" "$build" "$src" can
finish
