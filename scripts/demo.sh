#!/bin/sh
# The main job: the closed-loop HIL demo (hilsim run + hilsim-ecu over UDP
# loopback, in real time), with its trace, plot and summary in BUILD/demo.
set -eu
build=${1:-build}
exec "$build/hilsim" demo --out "$build/demo"
