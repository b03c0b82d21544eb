#!/bin/sh
# The whole suite (make -k test) beside `stress-ng --cpu 2`, as a user's
# busy CI box runs it: two workers that keep the machine's CPUs busy for
# the suite's whole length. Not part of CI (it takes the suite's time
# again); `make test-loaded` installs stress-ng first. Fails, naming it,
# when stress-ng is missing: a loaded run without the load would be a lie.
# usage: scripts/test-loaded.sh [MAKE]
set -u
make=${1:-make}
if ! command -v stress-ng >/dev/null 2>&1; then
	echo "test-loaded: stress-ng not found (scripts/install-deps.sh --bench installs it)" >&2
	exit 2
fi
stress-ng --cpu 2 --quiet &
sp=$!
trap 'kill $sp 2>/dev/null; wait $sp 2>/dev/null' EXIT INT TERM
sleep 2
if ! kill -0 $sp 2>/dev/null; then
	echo "test-loaded: stress-ng --cpu 2 exited at once" >&2
	exit 2
fi
echo "test-loaded: stress-ng --cpu 2 (pid $sp) beside the suite; load average $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s)
# -k: every part runs, so each one that fails under load is named
$make -k test
rc=$?
echo "test-loaded: make -k test exited $rc after $(($(date +%s) - start)) s; load average" \
	"$(cut -d' ' -f1-3 /proc/loadavg)"
exit $rc
