#!/bin/sh
# PIL against the real counterpart: the STM32F405 firmware (build/firmware)
# in QEMU's netduinoplus2 on a host pty. Without qemu-system-arm or the
# firmware this fails; it never skips (scripts/install-deps.sh installs QEMU).
# usage: test_pil.sh HILSIM FIRMWARE_DIR SOURCE_DIR
set -u
hs=$1
fwdir=$2
. "$3/tests/cli/lib.sh"

if ! command -v qemu-system-arm >/dev/null 2>&1; then
	echo "FAIL: qemu-system-arm not found: run scripts/install-deps.sh"
	exit 1
fi
check "the firmware was built ($fwdir/hilsim-fw.elf)" test -r "$fwdir/hilsim-fw.elf"
# the law runs in float32 on the target: no double-precision helper linked
check "no double-precision arithmetic in the firmware ($(arm-none-eabi-nm "$fwdir/hilsim-fw.elf" | grep -c __aeabi_d) helpers)" \
	sh -c "! arm-none-eabi-nm '$fwdir/hilsim-fw.elf' | grep -q __aeabi_d"
# the board build (HSE and PLL, for a real STM32F4) compiles too
cmake -S "$3/firmware" -B "$tmp/fw-board" -DHS_FW_TARGET=board \
	-DCMAKE_TOOLCHAIN_FILE="$3/firmware/cmake/arm-none-eabi.cmake" >/dev/null 2>&1 &&
	cmake --build "$tmp/fw-board" >"$tmp/board.log" 2>&1
check "the board build compiles ($(grep -m1 -i error "$tmp/board.log"))" test -r "$tmp/fw-board/hilsim-fw.elf"

# The speed reached each setpoint, read from the trace independently of
# hilsim's metrics: the true motor speed's mean over the last 0.1 s before
# each next step (plant time, shifted by the first command) within 1 %.
speeds_reached() { # OUT
	dir=$1
	t0=$(awk -F, 'NR > 1 && $10 == 1 { print $1; exit }' "$dir/trace.csv")
	for step in "0.6 3000" "1.4 6000"; do
		set -- $step
		mean=$(awk -F, -v a="$1" -v t0="$t0" 'NR > 1 && $1 >= t0 + a - 0.1 && $1 < t0 + a { s += $7; n++ }
			END { printf "%.1f", s / n * 60 / (2 * 3.14159265358979) }' "$dir/trace.csv")
		check "speed before firmware t = $1 s is $2 rpm within 1 % (mean $mean)" \
			awk -v m="$mean" -v w="$2" 'BEGIN { exit !(m > 0.99 * w && m < 1.01 * w) }'
	done
}
link_clean() { # OUT: hilsim saw no framing or CRC error, read from the run's own JSON
	for reason in framing bad_crc short long bad_magic; do
		check "no $reason frames" grep -q "\"$reason\": 0[,}]" "$1/run.json"
	done
}

# --- lockstep (the default): a 1.5 s closed loop, 0.7 s of steps, then the
# firmware's 0.8 s tail; twice, and the two traces are the same bytes ---
out=$tmp/loop
"$hs" pil -o "$out" -s "0=0,0.1=3000,0.7=6000" --no-plot >"$tmp/loop.out" 2>"$tmp/loop.err"
rc=$?
check "pil exits 0 when every step meets the demo's bounds (got $rc: $(tail -3 "$tmp/loop.err"))" test $rc = 0
[ $rc = 0 ] || sed -n '/step response/,$p' "$tmp/loop.out" # which step, and the timing
check "pil prints the side-by-side table" grep -q "PIL (float32)" "$tmp/loop.out"
check "and the host float and double rows" grep -q "host double" "$tmp/loop.out"
check "it says it ran in lockstep with QEMU counting instructions" \
	grep -q "(-icount shift=3,sleep=off)" "$tmp/loop.out"
check "the firmware finished and said so on its console" grep -q "^hilsim-fw: done:" "$out/console.log"
check "its console has the step profile and the stack" \
	grep -q "^hilsim-fw: step profile (SysTick cycles, 16-cycle bins): n 1501 mean [1-9][0-9]* p99 [1-9][0-9]* max [1-9][0-9]*; stack [1-9][0-9]* of [1-9][0-9]* bytes used" "$out/console.log"
check "pil prints the profile in instructions and its share of the period" \
	grep -q "control step over 1501 steps: mean [0-9]*, p99 [0-9]*, max [0-9]* instructions" "$tmp/loop.out"
# the profile's own figures: p99 within max, mean within both, and the
# instructions are the cycles at 8 ns an instruction and 168 MHz (1.344 each)
prof=$(sed -n 's/.*n 1501 mean \([0-9]*\) p99 \([0-9]*\) max \([0-9]*\);.*/\1 \2 \3/p' "$out/console.log")
insns=$(sed -n 's/.*mean \([0-9]*\), p99 [0-9]*, max \([0-9]*\) instructions.*/\1 \2/p' "$tmp/loop.out")
check "mean <= p99 <= max + 16 cycles ($prof)" sh -c "set -- $prof; [ \$1 -le \$2 ] && [ \$2 -le \$((\$3 + 16)) ]"
check "instructions = cycles / 1.344 ($prof; $insns)" sh -c "set -- $prof $insns; awk -v c=\$3 -v i=\$5 'BEGIN { exit !(i > c / 1.344 - 1 && i < c / 1.344 + 1) }'"
check "no reply reached it stale" grep -q " 0 stale replies" "$out/console.log"
link_clean "$out"
check "1.5 s of firmware time: 1501 commands" grep -q '"commands": 1501,' "$out/run.json"
speeds_reached "$out"
"$hs" pil -o "$tmp/loop2" -s "0=0,0.1=3000,0.7=6000" --no-plot --no-compare >/dev/null 2>&1
check "a second lockstep run: the same trace, byte for byte" cmp "$out/trace.csv" "$tmp/loop2/trace.csv"
p1=$(grep -o 'n 1501 mean.*max [0-9]*' "$out/console.log")
p2=$(grep -o 'n 1501 mean.*max [0-9]*' "$tmp/loop2/console.log")
check "and the same step profile ($p1; $p2)" test -n "$p1" -a "$p1" = "$p2"

# --- free pace: the firmware's own tick, time-scaled ---
out=$tmp/free
# at time scale 16, not the default 8: at 8 a reply round trip of p99
# 9.4 ms (the default's own margin is 8 ms; CI's ASan run before 5ca5c6c) left
# the firmware a period stale and the first step overshot 10.7 %; the
# bounds judge the control law on the target, not the VM's scheduler
# (free pace is the host's: a step missed on a host that lost time is
# inconclusive, exit 3, and run again, twice at most)
for try in 1 2 3; do
	"$hs" pil --pace free --time-scale 16 -o "$out" -s "0=0,0.1=3000,0.7=6000" --no-plot \
		--no-compare >"$tmp/free.out" 2>"$tmp/free.err"
	rc=$?
	[ $rc = 3 ] || break
	echo "free pace, try $try: $(grep INCONCLUSIVE "$tmp/free.err")"
done
check "free pace: exit 0 (got $rc on try $try: $(tail -3 "$tmp/free.err"))" test $rc = 0
[ $rc = 0 ] || sed -n '/step response/,$p' "$tmp/free.out"
check "free pace: its console reports its reply round trip" grep -q "^hilsim-fw: reply round trip" "$out/console.log"
link_clean "$out"
check "free pace: 1501 commands" grep -q '"commands": 1501,' "$out/run.json"
speeds_reached "$out"

# --- QEMU killed mid-run: the watchdog fires, a clear error, exit 1 ---
out=$tmp/kill
"$hs" pil --pace free -o "$out" -s "0=0,0.1=3000,9=3000" --no-plot --no-compare >"$tmp/kill.out" 2>"$tmp/kill.err" &
pil=$!
for _ in $(seq 1 300); do
	grep -q '"commands": [1-9]' "$out/status.json" 2>/dev/null && break
	sleep 0.05
done
sleep 3
pkill -KILL -f "qemu-system-arm.*$out/params.bin"
wait $pil
rc=$?
check "pil exits 1 when QEMU dies mid-run (got $rc)" test $rc = 1
check "and says so" grep -q "QEMU exited" "$tmp/kill.err"
check "the watchdog fired: a command timeout in the run's JSON" grep -q '"timeouts": [1-9]' "$out/run.json"
# the trace is complete up to the end: one row per step, no step missing,
# and the last rows carry the timeout status bit (16) with duty 0
check "the trace has one row per step" awk -F, 'NR > 1 { if (NR > 2 && $1 - prev > 0.0015) exit 1; prev = $1 }' "$out/trace.csv"
check "it ends in the watchdog's safe state" sh -c "tail -1 '$out/trace.csv' | awk -F, '{ exit !(\$3 == 0 && int(\$11 / 16) % 2 == 1) }'"

# --- a firmware that faults at start: no HELLO, exit 1, its console shown ---
"$hs" pil --hello-timeout 3 -o "$tmp/fault" --no-plot "$fwdir/hilsim-fw-fault.elf" >/dev/null 2>"$tmp/fault.err"
rc=$?
check "a faulting firmware: exit 1 (got $rc)" test $rc = 1
check "no HELLO, said" grep -q "no HELLO from the firmware within 3.0 s" "$tmp/fault.err"
check "with the console's last lines" grep -q "hilsim-fw: FAULT" "$tmp/fault.err"

# --- usage ---
"$hs" pil --pace free --time-scale 0 >/dev/null 2>"$tmp/u.err"
check "--time-scale 0 is a usage error" test $? = 2
"$hs" pil --time-scale 4 >/dev/null 2>"$tmp/u.err"
check "--time-scale without --pace free is a usage error" test $? = 2
check "that says to add --pace free" grep -q "time-scale paces the free run: add --pace free" "$tmp/u.err"
"$hs" pil --pace fast >/dev/null 2>"$tmp/u.err"
check "--pace takes lockstep or free" grep -q "pace fast: lockstep (the default) or free" "$tmp/u.err"
"$hs" demo --ecu xyz >/dev/null 2>"$tmp/u.err"
check "demo --ecu takes host or pil only" grep -q "must be host or pil" "$tmp/u.err"
"$hs" pil -o "$tmp/nofw" /no/such.elf >/dev/null 2>"$tmp/nofw.err"
check "a missing firmware names it" grep -q "/no/such.elf" "$tmp/nofw.err"
finish
