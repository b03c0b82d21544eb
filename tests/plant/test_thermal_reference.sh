#!/bin/sh
# The thermal model coupled to the motor against SciPy's reference
# (tests/plant/thermal_reference.py: the continuous model with R and Kt
# following the temperatures at every instant): a loaded motor warming by
# 158 K in 60 s (short thermal time constants, so a run stays short), at
# 1 kHz and 10 kHz, with and without inductance; and the trace's column,
# the record and its replay.
# usage: test_thermal_reference.sh HILSIM SOURCE_DIR
set -u
hs=$1
src=$2
. "$src/tests/cli/lib.sh"
cat >"$tmp/warm.ini" <<EOT
[motor]
R_ohm = 2.45
L_H = 0.513e-3
Kt_Nm_per_A = 0.0538
Ke_V_s_per_rad = 0.0538
Vbat_V = 48
J_kg_m2 = 3.47e-6
b_Nm_s_per_rad = 1e-6
[encoder]
cpr = 2000
[thermal]
Rth_winding_housing_K_per_W = 1.7
Rth_housing_ambient_K_per_W = 6
tau_winding_s = 2
tau_motor_s = 30
Kt_tempco_per_K = -0.002
EOT
ref() { /usr/bin/python3 "$src/tests/plant/thermal_reference.py" "$@"; }
# the bounds (thermal_reference.py says why): the coefficients redone per
# 1e-5 of R or Kt; the losses' end-point mean square over the start's
# current transient, which 10 kHz resolves 15x better
"$hs" sim -q --motor "$tmp/warm.ini" --dt 1e-3 -T 60 --duty 0.5 --load-torque 0.12 --every 100 -o "$tmp/w3.csv"
ref "$tmp/warm.ini" "$tmp/w3.csv" 0.5 0.12 2e-4 6e-4 >"$tmp/r.txt"
check "1 kHz with L: $(cat "$tmp/r.txt")" test $? = 0
"$hs" sim -q --motor "$tmp/warm.ini" --dt 1e-4 -T 60 --duty 0.5 --load-torque 0.12 --every 1000 -o "$tmp/w4.csv"
ref "$tmp/warm.ini" "$tmp/w4.csv" 0.5 0.12 5e-5 6e-5 >"$tmp/r.txt"
check "10 kHz with L: $(cat "$tmp/r.txt")" test $? = 0
check "the sim trace ends with the winding_C column" \
	sh -c "head -1 '$tmp/w3.csv' | grep -q ',counts,winding_C$'"
check "and warms by over 100 K" awk -F, 'END { exit !($9 > 125) }' "$tmp/w3.csv"
"$hs" sim --motor "$tmp/warm.ini" --dt 1e-3 -T 1 --duty 0.5 --load-torque 0.12 -o /dev/null 2>"$tmp/sum.txt"
check "sim's summary gives the winding's end temperature ($(tail -1 "$tmp/sum.txt"))" \
	grep -q "^sim: at t = 1 s: winding [0-9.]* C (from 25 C ambient)$" "$tmp/sum.txt"
# the quasi-static model (L = 0): its current jumps with the voltage
sed 's/^L_H = .*/L_H = 0/' "$tmp/warm.ini" >"$tmp/warm0.ini"
"$hs" sim -q --motor "$tmp/warm0.ini" --dt 1e-3 -T 60 --duty 0.5 --load-torque 0.12 --every 100 -o "$tmp/w0.csv"
ref "$tmp/warm0.ini" "$tmp/w0.csv" 0.5 0.12 2e-4 6e-4 >"$tmp/r.txt"
check "1 kHz without L: $(cat "$tmp/r.txt")" test $? = 0

# a scenario: the winding judged; a record of the session replays byte for byte
cat >"$tmp/warm-scn.ini" <<EOT
[scenario]
name = warm
motor = $tmp/warm.ini
period_us = 1000
mode = lockstep
duration_s = 20
[ecu]
kind = builtin
setpoint = 0=0,0.05=3000
[event load]
type = load_step
at_s = 0.5
value_Nm = 0.1
[assert cool-enough]
type = max_winding_temp
max_C = 125
[assert too-strict]
type = max_winding_temp
max_C = 30
from_s = 10
EOT
"$hs" test --no-plot -o "$tmp/scn" "$tmp/warm-scn.ini" >"$tmp/scn.out" 2>&1
check "a scenario with one limit too strict exits 1" test $? = 1
check "it passes max_C = 125" grep -q "PASS warm/cool-enough: peak winding temperature" "$tmp/scn.out"
check "and fails max_C = 30, naming the peak" grep -q "FAIL warm/too-strict: peak winding temperature [0-9.]* C at" "$tmp/scn.out"
check "its trace has the winding_C column" sh -c "head -1 '$tmp/scn/warm/trace.csv' | grep -q ',faults,winding_C$'"
sed "s|^motor = .*|motor = re30-48v|" "$tmp/warm-scn.ini" >"$tmp/cold-scn.ini"
"$hs" test --no-plot -o "$tmp/cold" "$tmp/cold-scn.ini" >/dev/null 2>"$tmp/cold.err"
check "max_winding_temp on a motor without [thermal] exits 2" test $? = 2
check "naming the file, line and what is missing ($(cat "$tmp/cold.err"))" \
	grep -q "cold-scn.ini:[0-9]*: \[assert cool-enough\] type = max_winding_temp: axis 0's motor has no \[thermal\] model" "$tmp/cold.err"

# cooling_loss: the same scenario with the housing's cooling cut to a
# third from 2 s on runs hotter, and the fault needs a thermal model
sed 's/^\[assert too-strict\]/[fault vent]\ntype = cooling_loss\nat_s = 2\nfactor = 3\n\n&/' \
	"$tmp/warm-scn.ini" >"$tmp/vent-scn.ini"
"$hs" test --no-plot -o "$tmp/vent" "$tmp/vent-scn.ini" >/dev/null 2>&1
end_T() { awk -F, 'END { print $13 }' "$1"; }
check "with cooling_loss the winding ends hotter ($(end_T "$tmp/vent/warm/trace.csv") C against $(end_T "$tmp/scn/warm/trace.csv") C)" \
	awk -v a="$(end_T "$tmp/vent/warm/trace.csv")" -v b="$(end_T "$tmp/scn/warm/trace.csv")" 'BEGIN { exit !(a > b + 0.5) }'
printf '[scenario]\nname = vent-cold\nmotor = re30-48v\nduration_s = 1\n[ecu]\nkind = builtin\nsetpoint = 0=1000\n[fault vent]\ntype = cooling_loss\nat_s = 0.5\nfactor = 3\n' >"$tmp/vent-cold.ini"
"$hs" test --no-plot -o "$tmp/vc" "$tmp/vent-cold.ini" >/dev/null 2>"$tmp/vc.err"
check "cooling_loss on a motor without [thermal] exits 2" test $? = 2
check "naming the fault ($(cat "$tmp/vc.err"))" grep -q "vent-cold.ini:[0-9]*: \[fault vent\] type = cooling_loss: axis 0's motor has no \[thermal\] model" "$tmp/vc.err"

record_session "" " with a thermal motor" 1 --motor "$tmp/warm.ini"
check "the record carries the thermal keys" grep -q "^#! tau_winding_s=" "$tmp/rec.txt"
check "... and the trace winding_C" grep -q ",winding_C$" "$tmp/live.csv"
check "which is warmer at its end than at its start" awk -F, 'NR == 2 { a = $13 } END { exit !($13 > a) }' "$tmp/live.csv"
finish
