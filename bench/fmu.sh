#!/bin/sh
# The FMU figures (bench/bench_fmu.c): the exported motor FMU's doStep
# against the native plant step, and the FMU plant's cost per HIL period
# against the motor bank's, in one process.
# usage: sh bench/fmu.sh [BUILD]
set -eu
build=$(cd "${1:-build}" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/hilsim" fmu --dt 1e-4 -o "$tmp/motor.fmu" 2>/dev/null
"$build/bench_fmu" "$tmp/motor.fmu" "$(dirname "$0")/../examples/fmi/motor-map.ini"
