#!/bin/sh
# What the live view costs the real-time loop: a 1 kHz, 4-axis free-run
# session without the view, with a browser attached, and with the UDP stream
# too, alternated in one run (bench/web_bench.py says how).
#   usage: bench/web.sh [BUILD] [ROUNDS] [SECONDS]   (default build 5 10)
set -eu
build=${1:-build}
here=$(dirname "$0")
sh "$here/../scripts/install-npm.sh"
exec /usr/bin/python3 "$here/web_bench.py" "$build" "$here/.." "${2:-5}" "${3:-10}"
