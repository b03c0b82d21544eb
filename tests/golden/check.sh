#!/bin/sh
# The deterministic paths' outputs against the lines kept in the tree
# (tests/golden/baseline.txt; with "can", baseline-can.txt, inside
# SocketCAN). A difference names the files that changed. When a change of
# behaviour is meant, regenerate the baseline and say so in the commit:
#   sh tests/golden/behaviour.sh build >tests/golden/baseline.txt
#   scripts/uml-can.sh sh tests/golden/behaviour.sh build . can >tests/golden/baseline-can.txt
#   usage: sh tests/golden/check.sh BUILD SRC [can]
set -u
here=$(dirname "$0")
want=$here/baseline${3:+-$3}.txt
got=$(mktemp)
trap 'rm -f "$got"' EXIT
sh "$here/behaviour.sh" "$1" "$2" ${3:-} >"$got"
rc=$?
if ! diff -u "$want" "$got" >&2; then
	echo "FAIL: the outputs above differ from $want (a behaviour changed; if on purpose, regenerate it: see tests/golden/check.sh)" >&2
	exit 1
fi
[ $rc = 0 ] || {
	echo "FAIL: a command failed (above)" >&2
	exit 1
}
echo "ok: $(wc -l <"$want") outputs as in $want"
