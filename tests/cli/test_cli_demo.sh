#!/bin/sh
# hilsim demo judges itself: the closed loop on a 512-count encoder (the
# ECU learns it from hilsim's INFO; nobody passes --cpr) meets the same
# step bounds as the preset, and a setpoint the motor cannot reach (20000
# rpm, above its 8490 rpm no-load speed) makes it exit 1 with a message
# (that run with --web, in lockstep: the view reaches the hilsim run demo
# starts). The closed loop runs in real time on a VM whose stalls reach tens
# of ms, so a try that is not a pass (inconclusive, exit 3, on a host that
# lost time) is tried again, three tries at most; each try is printed.
# usage: test_cli_demo.sh HILSIM SOURCE_DIR
set -u
hs=$1
src=$2
. "$(dirname "$0")/lib.sh"

sed 's/^cpr = .*/cpr = 512/' "$src/presets/re30-48v.ini" >"$tmp/m512.ini"
ok=1
for try in 1 2 3; do
	"$hs" demo --no-plot --motor "$tmp/m512.ini" --out "$tmp/d" >"$tmp/demo.out" 2>&1
	ok=$?
	grep -E "^  [0-9]+ -> |MISSED|misses" "$tmp/demo.out" | sed "s/^/try $try: /"
	[ $ok = 0 ] && break
done
check "demo on a 512-count motor meets the bounds (exit 0)" test $ok = 0
"$hs" run --motor "$tmp/m512.ini" --link udp:127.0.0.1:0 -T 2 2>"$tmp/run.err" &
srv=$!
port=
for _ in $(seq 1 100); do
	port=$(sed -n 's/.*(port \([0-9]*\)).*/\1/p' "$tmp/run.err" | head -1)
	[ -n "$port" ] && break
	sleep 0.02
done
"$(dirname "$hs")/hilsim-ecu" --link "udp:127.0.0.1:${port:-1}" --setpoint 0=100 --duration 0.05 2>"$tmp/ecu.err" >/dev/null
kill $srv 2>/dev/null
wait $srv 2>/dev/null
srv=
check "the ECU takes cpr 512 from hilsim's INFO" grep -q "512 counts" "$tmp/ecu.err"

# (with the live view on: demo hands --web to the hilsim run it starts; in
# lockstep, since in real time a missed step on a host that lost time, as
# this VM now and then does, is inconclusive, exit 3, not the ECU's failure)
"$hs" demo --lockstep --no-plot --setpoint "0=0,0.1=20000" --out "$tmp/far" --web 127.0.0.1:0 >"$tmp/far.out" 2>&1
check "an unreachable setpoint makes demo exit 1" test $? = 1
check "demo's hilsim run serves the live view" grep -q "live view on http://127.0.0.1:[0-9]*/" "$tmp/far.out"
check "saying which steps missed" grep -q "FAILED: 1 step missed the bounds above" "$tmp/far.out"
check "and marking it in the table" grep -q "MISSED" "$tmp/far.out"

finish
