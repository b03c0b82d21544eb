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
