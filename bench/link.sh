#!/bin/sh
# Command-to-reply round trip over UDP loopback: hilsim run --mode lockstep
# against a bare C UDP echo server, both under chrt -f 80, the same client.
#   usage: bench/link.sh [BUILD]   env: N (20000 round trips), PRIO (80)
set -eu
build=${1:-build}
n=${N:-20000}
prio=${PRIO:-80}
port_echo=47911
port_hs=47912
"$build/bench_link" echo $port_echo &
echo_pid=$!
chrt -p -f "$prio" $echo_pid >/dev/null
chrt -f "$prio" "$build/hilsim" run -q --mode lockstep --link "udp:127.0.0.1:$port_hs" --watchdog 0 &
hs_pid=$!
trap 'kill $echo_pid $hs_pid 2>/dev/null' EXIT
sleep 0.3
bare=$(chrt -f "$prio" "$build/bench_link" client $port_echo "$n")
hs=$(chrt -f "$prio" "$build/bench_link" client $port_hs "$n")
echo "$n round trips each, client and servers at SCHED_FIFO $prio"
echo "| server | p50 us | p99 us | p99.9 us | max us | round trips/s |"
echo "|---|---:|---:|---:|---:|---:|"
echo "$bare" | awk '{ printf "| bare UDP echo | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5 }'
echo "$hs" | awk '{ printf "| hilsim run --mode lockstep | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5 }'
echo "$bare $hs" | awk '{ printf "\nhilsim adds: p50 %+.1f us, p99.9 %+.1f us; lockstep SIL throughput %s steps/s\n", $7 - $1, $9 - $3, $11 }'
