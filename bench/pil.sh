#!/bin/sh
# PIL timing, in one run, against hilsim-ecu over UDP as the baseline:
#   - command inter-arrival p50/p99/max/mean as hilsim saw it (hilsim run
#     --mode lockstep takes each command as it comes: 1 us bins), and the
#     ECU's clock against hilsim's over the run (drift, ppm);
#   - the reply round trip as the ECU measured it with its own clock
#     (hilsim-ecu: CLOCK_MONOTONIC; the firmware: its SysTick).
# Runs: hilsim-ecu at 1 kHz over UDP for 10 s; the firmware in QEMU at full
# speed (time scale 1) for 10 s, without and with -icount shift=auto,sleep=on;
# the firmware time-scaled x8 (as hilsim pil --pace free runs it) for 2.5 s
# of its time; then the firmware in lockstep (the default): its step profile.
# Writes the histograms (gap_us,count) beside. Report only; no goal yet.
#   usage: bench/pil.sh [BUILD] [OUT]
set -eu
build=${1:-build}
out=${2:-bench-pil-out}
hs=$build/hilsim
mkdir -p "$out"
json() { sed -n "s/.*\"$2\": \([-0-9.e+]*\).*/\1/p" "$1" | head -1; }

# the baseline: hilsim-ecu, paced by CLOCK_MONOTONIC, over UDP loopback
port=47931
"$hs" run --mode lockstep --link udp:127.0.0.1:$port --exit-after-idle 0.5 -q \
	--summary-json "$out/udp.json" --arrivals "$out/udp-arrivals.csv" &
srv=$!
sleep 0.3
"$build/hilsim-ecu" --link udp:127.0.0.1:$port -s "0=0,0.1=3000" -T 10 --priority 70 \
	2>"$out/udp-ecu.err"
wait $srv
udp_rtt=$(sed -n 's/.*p50 \([0-9.]*\) p99 \([0-9.]*\) max \([0-9.]*\) us/\1 \2 \3/p' "$out/udp-ecu.err")

# the firmware paced by its own tick: hilsim pil --pace free --measure-link
# (hilsim run --mode lockstep on its pty, taking each command as it comes)
pil() { # NAME ARGS...
	name=$1
	shift
	"$hs" pil --pace free --measure-link --no-compare --no-plot -s "0=0,0.1=3000" -o "$out/$name" "$@" \
		>"$out/$name.out" 2>"$out/$name.err" || true
}
pil fw-x1 --time-scale 1 -T 10
pil fw-x1-icount --time-scale 1 -T 10 --icount
pil fw-x8 --time-scale 8 -T 2.5

row() { # LABEL JSON SCALE RTT(p50 p99 max) OVERRUNS
	j=$2
	span=$(json "$j" arrival_span_s)
	per=$(json "$j" arrival_periods)
	drift=$(awk -v s="$span" -v p="$per" -v k="$3" 'BEGIN { printf "%+.0f", (s / (p * 1e-3 * k) - 1) * 1e6 }')
	set -- "$1" "$j" "$3" $4 "$5"
	printf "| %s | %s | %s | %s | %s | %s | %s / %s / %s | %s |\n" "$1" \
		"$(json "$2" arrival_mean_us)" "$(json "$2" arrival_p50_us)" "$(json "$2" arrival_p99_us)" \
		"$(json "$2" arrival_max_us)" "$drift" "$4" "$5" "$6" "$7"
}
# a quantile beyond the histogram's 10 periods reads as the max: say so
fw_rtt() {
	sed -n 's/.*n \([0-9]*\) (\([0-9]*\) beyond.*p50 \([0-9]*\) p99 \([0-9]*\) max \([0-9]*\) us/\1 \2 \3 \4 \5/p' \
		"$out/$1/console.log" | awk '{ f = $2 / $1; p = f > 0.5 ? "over-10-periods" : $3;
		q = f > 0.01 ? "over-10-periods" : $4; printf "%s %s %s", p, q, $5 }'
}
fw_over() { sed -n 's/.*periods, \([0-9]*\) overruns.*/\1/p' "$out/$1/console.log"; }

echo "| ECU | mean gap us | p50 us | p99 us | max us | clock drift ppm | reply round trip p50 / p99 / max us (ECU's clock) | ECU overruns |"
echo "|---|---:|---:|---:|---:|---:|---|---:|"
row "hilsim-ecu, UDP, 1 kHz" "$out/udp.json" 1 "$udp_rtt" "-"
for r in fw-x1 fw-x1-icount fw-x8; do
	case $r in
	fw-x1) label="firmware in QEMU, 1 kHz (time scale 1)" ;;
	fw-x1-icount) label="firmware in QEMU, 1 kHz, -icount shift=auto,sleep=on" ;;
	fw-x8) label="firmware in QEMU, time scale 8 (8 ms periods)" ;;
	esac
	k=1
	[ "$r" = fw-x8 ] && k=8
	row "$label" "$out/$r/run.json" $k "$(fw_rtt $r)" "$(fw_over $r)"
done
echo
# lockstep (hilsim pil's default): no clock to measure, but the control
# step's execution-time profile, in instructions under QEMU -icount
"$hs" pil --no-compare --no-plot -s "0=0,0.1=3000" -T 2.5 -o "$out/fw-lockstep" \
	>"$out/fw-lockstep.out" 2>&1 || true
echo "lockstep, 2.5 s: $(sed -n 's/^ *\(control step over .*\)/\1/p' "$out/fw-lockstep.out")"
echo "  ($(sed -n 's/.*lockstep: its time is its step count (\(.*\) of wall time).*/\1/p' "$out/fw-lockstep.out") of wall time)"
echo
echo "histograms: $out/*/run.json and hilsim run --arrivals CSVs; firmware consoles: $out/fw-*/console.log"
