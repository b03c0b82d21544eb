#!/bin/sh
# hilsim run and hilsim-ecu as separate processes over real UDP loopback.
# usage: test_cli_hil.sh HILSIM HILSIM_ECU
set -u
hs=$1
ecu=$2
. "$(dirname "$0")/lib.sh"

check "run --help exits 0" "$hs" run --help >/dev/null
check "hilsim-ecu --help exits 0" "$ecu" --help >/dev/null
"$hs" run --link tcp:1 2>"$tmp/e"
check "bad link spec exits 2" test $? = 2
check "and says what a link looks like" grep -q "udp:PORT" "$tmp/e"

# A bind other machines can reach needs --allow (or --allow any, said on purpose).
"$hs" run --link udp:0.0.0.0:0 -T 0.05 -q 2>"$tmp/e"
check "udp:0.0.0.0 without --allow exits 2" test $? = 2
check "and says to give --allow" grep -q -- "--allow ADDR" "$tmp/e"
"$hs" run --link udp:0.0.0.0:0 --allow any -T 0.05 -q 2>"$tmp/e"
check "with --allow any it runs" test $? = 0
check "and warns of the exposure" grep -q "reachable from other machines; --allow any" "$tmp/e"

# A full disk: said once, when it happens; the session runs to its end; exit 1.
"$hs" run --trace /dev/full -T 0.3 --summary-json "$tmp/full.json" 2>"$tmp/full.err"
check "trace on a full disk exits 1" test $? = 1
check "the failure is said once, as it happens" test "$(grep -c 'writing the trace failed at row' "$tmp/full.err")" = 1
check "the summary says the trace is incomplete" grep -q "the trace /dev/full is incomplete" "$tmp/full.err"
json_n() { sed -n "s/.*\"$2\": \([0-9]*\).*/\1/p" "$1" | head -1; }
check "the real-time loop went through its 300 periods, each run or skipped ($(json_n "$tmp/full.json" cycles) + $(json_n "$tmp/full.json" missed))" \
	test $(($(json_n "$tmp/full.json" cycles) + $(json_n "$tmp/full.json" missed))) = 300

# hilsim-ecu's error exits are clean (the sanitizer build checks for leaks)
"$ecu" --link udp:127.0.0.1:9 --log /nonexistent/dir/x.csv 2>/dev/null
check "hilsim-ecu with an unwritable --log exits 2" test $? = 2
"$ecu" --link tcp:1 2>/dev/null
check "hilsim-ecu with a bad link exits 2" test $? = 2

# A serial link too slow for the replies is refused, saying the minimum; --force runs it.
/usr/bin/python3 - "$hs" >"$tmp/baud.txt" 2>&1 <<'PY'
import os, pty, subprocess, sys
m, s = pty.openpty(); name = os.ttyname(s)
for baud, extra in ((115200, []), (115200, ['--force']), (921600, [])):
    r = subprocess.run([sys.argv[1], 'run', '--link', 'serial:%s:%d' % (name, baud), '-T', '0.05', '-q'] + extra,
                       capture_output=True, text=True)
    print(baud, ' '.join(extra) or '-', r.returncode, r.stderr.replace('\n', ' '))
PY
check "serial at 115200 baud for 1 kHz replies exits 2" grep -q "^115200 - 2 " "$tmp/baud.txt"
check "and gives the minimum baud" grep -q "needs at least 620000 baud" "$tmp/baud.txt"
check "--force runs it anyway" grep -q "^115200 --force 0 " "$tmp/baud.txt"
check "921600 baud is enough" grep -q "^921600 - 0 " "$tmp/baud.txt"

# --status-json: rewritten while it runs (whole files only), final at the end
start_server "$tmp/st.log" --status-json "$tmp/status.json" -T 2.5
sleep 1.6
check "--status-json exists while running" test -s "$tmp/status.json"
check "and is whole JSON" /usr/bin/python3 -c "import json,sys; json.load(open(sys.argv[1]))" "$tmp/status.json"
c1=$(sed -n 's/.*"cycles": \([0-9]*\).*/\1/p' "$tmp/status.json")
sleep 0.6
c2=$(sed -n 's/.*"cycles": \([0-9]*\).*/\1/p' "$tmp/status.json")
check "and rewritten each second (cycles $c1 -> $c2)" test "${c2:-0}" -gt "${c1:-0}"
wait $srv
srv=
check "with the final counts at the end: 2500 periods, run or skipped ($(json_n "$tmp/status.json" cycles) + $(json_n "$tmp/status.json" missed))" \
	test $(($(json_n "$tmp/status.json" cycles) + $(json_n "$tmp/status.json" missed))) = 2500
check "and no temporary file left" test ! -e "$tmp/status.json.tmp"

# Closed loop in real time: the reference ECU brings re30-48v to 3000 rpm.
# Bound: the PI zero cancels the mechanical pole, so the loop is first order
# with crossover wc = Ki * Vbat/Ke = 0.168 * 894.7 = 150 rad/s (tau 6.7 ms).
# Into 1 % takes ln(100)*tau = 31 ms, plus up to 2 periods of link delay and
# the 150 Hz speed filter (1 ms): 35 ms. We allow 50 ms, then require every
# sample within 1 % (2970..3030 rpm) until the ECU stops.
start_server "$tmp/run.log" --period 1000 --trace "$tmp/trace.csv" --exit-after-idle 0.03
check "server reported its port" test -n "$port"
timeout 30 "$ecu" -q --link "udp:127.0.0.1:$port" --setpoint "0=3000" --duration 0.6 --log "$tmp/ecu.csv"
check "hilsim-ecu exits 0" test $? = 0
wait $srv
check "hilsim run exits 0 when idle" test $? = 0
srv=
out=$(awk -F, 'NR > 1 && $3 > 0 && t0 == "" { t0 = $1 }
	NR > 1 && t0 != "" { rpm = $7 * 60 / 6.283185307; t = $1 - t0
	  if (t >= 0.05 && t <= 0.55) { n++; if (rpm < 2970 || rpm > 3030) bad++; if (rpm > max) max = rpm; if (min == "" || rpm < min) min = rpm }
	  if (t10 == "" && rpm >= 2970) t10 = t }
	END { printf "%d %d %.1f %.1f %.4f", n, bad, min, max, t10 }' "$tmp/trace.csv")
set -- $out
check "closed loop: 500 samples in the hold window (got $1)" test "$1" -ge 490
check "closed loop: within 1 % of 3000 rpm from 50 ms on (min $3, max $4; $2 outside)" test "$2" = 0
echo "closed loop: first within 1 % at $5 s after the first command"

# Lockstep: the same command sequence gives the same reply bytes.
for k in 1 2; do
	start_server "$tmp/ls$k.log" --mode lockstep --exit-after-idle 0.3
	timeout 30 "$ecu" -q --lockstep --link "udp:127.0.0.1:$port" --setpoint "0=0,0.05=2500,0.2~5000" \
		--duration 0.4 --reply-log "$tmp/replies$k.hex"
	check "lockstep ecu $k exits 0" test $? = 0
	wait $srv
	srv=
done
check "lockstep: 401 replies logged" test "$(wc -l <"$tmp/replies1.hex")" = 401
check "lockstep: two runs, byte-identical replies" cmp -s "$tmp/replies1.hex" "$tmp/replies2.hex"

# SIGTERM: clean stop, trace flushed, exit 0.
start_server "$tmp/sig.log" --trace "$tmp/sig.csv"
sleep 0.3
kill -TERM $srv
wait $srv
check "SIGTERM: exit 0" test $? = 0
srv=
check "SIGTERM: summary printed" grep -q "wake latency" "$tmp/sig.log"
check "SIGTERM: trace has its header" test "$(head -1 "$tmp/sig.csv" | cut -d, -f1-3)" = "t_s,axis,duty"
check "SIGTERM: trace has rows" test "$(wc -l <"$tmp/sig.csv")" -gt 100

finish
