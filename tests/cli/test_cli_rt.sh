#!/bin/sh
# hilsim latency and hilsim sim --realtime from the command line. Nothing
# here asserts how fast the machine is: only what is reported, and that it
# is consistent.
# usage: test_cli_rt.sh HILSIM
set -u
hs=$1
. "$(dirname "$0")/lib.sh"

check "latency --help exits 0" "$hs" latency --help >/dev/null
"$hs" latency --help | grep -q -- "--loops"
check "latency --help documents cyclictest's -l" test $? = 0

"$hs" latency -q -l 300 -i 500 --json "$tmp/l.json" >"$tmp/l.txt"
check "latency -l 300 exits 0" test $? = 0
for key in min_us avg_us p50_us p99_us p999_us max_us overruns cycles histogram; do
	check "json has $key" grep -q "\"$key\"" "$tmp/l.json"
done
check "json counts 300 cycles" grep -q '"cycles": 300,' "$tmp/l.json"
# the histogram counts (plus overflow) add up to the cycle count
total=$(tr -d '\n' <"$tmp/l.json" | sed 's/.*"overflow": \([0-9]*\), "counts": \[\([0-9, ]*\)\].*/\1 \2/' | tr ', ' '\n\n' | awk '{s += $1} END {print s}')
check "histogram + overflow = 300 (got $total)" test "$total" = 300
check "summary shows overruns" grep -q "overruns" "$tmp/l.txt"

"$hs" latency -q -l 100 -i 1000 --wake hybrid --margin 200 --histogram 50 >"$tmp/h.txt"
check "hybrid with -h prints the histogram" grep -q "# histogram of wake latency" "$tmp/h.txt"

for d in 1e30 inf nan -1; do
	"$hs" latency -D "$d" 2>/dev/null
	check "latency -D $d exits 2 (not one cycle and 0)" test $? = 2
done
"$hs" latency -i 5 -l 10 2>/dev/null
check "interval below 20 us exits 2" test $? = 2
"$hs" latency --wake nap -l 10 2>/dev/null
check "unknown wake mode exits 2" test $? = 2
"$hs" latency -p 100 -l 10 2>/dev/null
check "priority 100 exits 2" test $? = 2
"$hs" latency --require-rt -l 10 2>"$tmp/e"
check "require-rt without -p exits 2" test $? = 2
check "and says it needs -p" grep -q "needs a SCHED_FIFO priority" "$tmp/e"

if [ "$(id -u)" = 0 ] && command -v setpriv >/dev/null; then
	setpriv --reuid=65534 --regid=65534 --clear-groups "$hs" latency -q -p 80 --require-rt -l 10 2>"$tmp/e"
	check "require-rt as nobody exits 2" test $? = 2
	check "and names SCHED_FIFO" grep -q "SCHED_FIFO priority 80: failed" "$tmp/e"
	setpriv --reuid=65534 --regid=65534 --clear-groups "$hs" latency -q -p 80 -l 10 2>"$tmp/e" >/dev/null
	check "without require-rt, nobody still runs (best effort)" test $? = 0
	chmod 755 "$tmp" && mkdir -m 777 "$tmp/pub"
	setpriv --reuid=65534 --regid=65534 --clear-groups "$hs" latency -p 80 -l 10 \
		--json "$tmp/pub/nobody.json" 2>"$tmp/e" >"$tmp/o"
	check "the refusal is reported (before the summary)" grep -q "SCHED_FIFO priority 80: failed" "$tmp/e"
	check "the summary says SCHED_OTHER, not SCHED_FIFO 80" grep -q "SCHED_OTHER (SCHED_FIFO 80 was refused)" "$tmp/o"
	check "the JSON says what was in force" grep -q '"policy_in_force": "SCHED_OTHER"' "$tmp/pub/nobody.json"
	setpriv --reuid=65534 --regid=65534 --clear-groups "$hs" sim --realtime --dt 1e-3 -T 0.02 --priority 80 \
		--out /dev/null 2>"$tmp/e"
	check "sim --realtime as nobody says SCHED_OTHER too" grep -q "SCHED_OTHER (SCHED_FIFO 80 was refused)" "$tmp/e"
	"$hs" latency -p 80 -l 10 2>/dev/null >"$tmp/o"
	check "root with -p 80 runs" test $? = 0
	check "and its summary says SCHED_FIFO 80" grep -q "wake sleep, SCHED_FIFO 80$" "$tmp/o"
fi

# A long offline sim stopped by SIGINT: a summary, and a complete trace of the steps made.
"$hs" sim --dt 1e-6 -T 100 --every 1000 --out "$tmp/int.csv" 2>"$tmp/int.err" &
simpid=$!
sleep 1
kill -INT $simpid
wait $simpid
check "SIGINT on sim exits 0" test $? = 0
check "and says where it stopped" grep -q "interrupted at t = " "$tmp/int.err"
check "and prints the summary" grep -q "^sim: .* steps of 1e-06 s" "$tmp/int.err"
check "the trace ends on a whole row" test "$(tail -c 1 "$tmp/int.csv" | od -An -c | tr -d ' ')" = '\n'

# run -T S is S seconds of plant time, and the wall time is bounded by it
# too: at a 50 us period this VM skips cycles, and the run went on (1.4 s
# of wall time, a trace to 1.06 s) until as many cycles had run as S holds.
timeout 20 "$hs" run -q -i 50 -T 0.5 --trace "$tmp/t50.csv" 2>"$tmp/t50.err"
check "run -i 50 -T 0.5 ends, exit 0 ($(tail -1 "$tmp/t50.err"))" test $? = 0
last=$(tail -1 "$tmp/t50.csv" | cut -d, -f1)
check "and its trace ends within 0.5 s of plant time (at $last s)" awk -v t="$last" 'BEGIN { exit !(t > 0 && t < 0.5) }'
"$hs" run -q -T 0.2 --summary-json "$tmp/t02.json" 2>/dev/null
check "run -T 0.2 at 1 ms: 200 cycles and 200 steps, run or skipped ($(grep -E '"(cycles|missed|steps)"' "$tmp/t02.json" | tr -d '\n '))" \
	sh -c "c=\$(sed -n 's/.*\"cycles\": \([0-9]*\).*/\1/p' '$tmp/t02.json' | head -1); m=\$(sed -n 's/.*\"missed\": \([0-9]*\).*/\1/p' '$tmp/t02.json' | head -1); test \$((c + m)) = 200"

# Real-time pacing changes when rows are computed, never what they are.
"$hs" sim -q --dt 1e-3 --duration 0.3 --duty 0.7 --out "$tmp/off.csv"
"$hs" sim -q --realtime --dt 1e-3 --duration 0.3 --duty 0.7 --out "$tmp/rt.csv"
check "sim --realtime exits 0" test $? = 0
check "sim --realtime trace is byte-identical to offline" cmp -s "$tmp/off.csv" "$tmp/rt.csv"
"$hs" sim --realtime --dt 1e-3 --duration 0.05 --out /dev/null 2>"$tmp/s"
check "sim --realtime prints the timing summary" grep -q "wake latency" "$tmp/s"
"$hs" sim --realtime --dt 1e-6 --out /dev/null 2>/dev/null
check "sim --realtime with dt below 20 us exits 2" test $? = 2
"$hs" sim --wake spin --out /dev/null 2>/dev/null
check "rt options without --realtime exit 2" test $? = 2

finish
