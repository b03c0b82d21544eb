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
cat >"$tmp/map.ini" <<EOT
[fmu]
vbat_V = 48
[axis1]
duty = axis1.duty
load = axis1.load_torque
counts = axis1.counts
angle = axis1.angle
cpr = 2000
speed = axis1.speed
current = axis1.current
torque = axis1.torque
voltage = axis1.voltage
EOT
"$build/bench_fmu" "$tmp/motor.fmu" "$tmp/map.ini"
