# Shared by the CLI test scripts: a temporary folder removed on exit, and
# check NAME COMMAND... which counts a pass or prints the failure. Each
# script ends with `finish`, printing "N passed, M failed".
tmp=$(mktemp -d)
srv=
trap 'if [ -n "$srv" ]; then kill $srv 2>/dev/null; fi; rm -rf "$tmp"' EXIT
pass=0
fail=0
check() {
	name=$1
	shift
	if "$@"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: $name"; fi
}
finish() {
	echo "$pass passed, $fail failed"
	test "$fail" = 0
}

# start_server LOG ARGS...: `$hs run` on an ephemeral UDP port in the
# background (pid in $srv); waits for its "(port N)" line and sets $port.
start_server() {
	log=$1
	shift
	timeout 30 "$hs" run --link udp:127.0.0.1:0 "$@" 2>"$log" &
	srv=$!
	port=
	for _ in $(seq 1 200); do
		port=$(sed -n 's/.*(port \([0-9]*\)).*/\1/p' "$log" | head -1)
		[ -n "$port" ] && break
		sleep 0.02
	done
}

# record_session TAG WHAT SECONDS RUN_ARGS...: `$hs run --record` driven by
# hilsim-ecu for SECONDS, then the record replayed; checks both exit 0, the
# record ends with its end line, and the replayed trace is the session's
# byte for byte ($tmp/liveTAG.csv, $tmp/recTAG.txt, $tmp/replayedTAG.csv).
record_session() {
	tag=$1 what=$2 secs=$3
	shift 3
	start_server "$tmp/run$tag.log" --trace "$tmp/live$tag.csv" --record "$tmp/rec$tag.txt" \
		--exit-after-idle 0.05 "$@"
	timeout 30 "${ecu:-$(dirname "$hs")/hilsim-ecu}" -q --link "udp:127.0.0.1:$port" \
		--setpoint "0=0,0.05=2000,0.3~5000" --duration "$secs"
	wait $srv
	check "run --record$what exits 0" test $? = 0
	srv=
	check "the record$what ends with its end line" grep -q "^end," "$tmp/rec$tag.txt"
	"$hs" replay -q --trace "$tmp/replayed$tag.csv" "$tmp/rec$tag.txt"
	check "replay$what exits 0" test $? = 0
	check "replayed trace$what = recorded session's trace" cmp -s "$tmp/live$tag.csv" "$tmp/replayed$tag.csv"
}
