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
