#!/bin/sh
# The power stage ([driver]) against an event-located reference of SciPy's
# (tests/plant/driver_reference.py: solve_ivp on the switched circuit, the
# diodes' conduction, the current limit and the friction as events): the
# small 12 V motor of tests/ident, coasting, with dead time through
# reversals and the diodes' dead zone, with the current limit averaged and
# chopping the PWM, both bridges, with and without inductance. Every row
# within 1 count, speed and current within 1e-9 of the run's peaks.
# usage: test_driver_reference.sh HILSIM SOURCE_DIR
set -u
hs=$1
src=$2
. "$src/tests/cli/lib.sh"
# motor NAME DUTY_MODE_LINE L_H DRIVER_LINES...
motor() {
	name=$1 dm=$2 l=$3
	shift 3
	{
		printf '[motor]\nR_ohm = 8\nL_H = %s\nKt_Nm_per_A = 0.0125\nKe_V_s_per_rad = 0.0125\n' "$l"
		printf 'Vbat_V = 12\nJ_kg_m2 = 1.2e-6\nb_Nm_s_per_rad = 1e-7\ntau_coulomb_Nm = 2e-4\n%s\n' "$dm"
		printf '[encoder]\ncpr = 512\n[driver]\n'
		printf '%s\n' "$@"
	} >"$tmp/$name.ini"
}
# case NAME DURATION WHAT: sim at 1 kHz, then the reference
case_() {
	"$hs" sim -q --motor "$tmp/$1.ini" --dt 1e-3 -T "$2" --duty-file "$tmp/$1.csv" -o "$tmp/$1.out"
	/usr/bin/python3 "$src/tests/plant/driver_reference.py" "$tmp/$1.ini" "$tmp/$1.out" "$tmp/$1.csv" 1e-3 >"$tmp/r.txt"
	check "$3: within 1 count and 1e-9 ($(cat "$tmp/r.txt"))" test $? = 0
}
coast='zero_duty = coast'
motor coast "" 0.6e-3 "drive = sign-magnitude" "$coast" "V_diode_V = 0.7"
printf 't_s,duty\n0,1\n0.1,0\n0.25,0.3\n0.3,0\n' >"$tmp/coast.csv"
case_ coast 0.5 "coasting at duty 0 (the current dies through the diodes, then 0), averaged"
dead='pwm_hz = 20000
dead_time_s = 1e-6
V_diode_V = 0.7'
motor dead "duty_mode = bipolar" 0.6e-3 "drive = sign-magnitude" "$dead"
printf 't_s,duty\n0,0.6\n0.1,-0.6\n0.25,0.02\n0.3,0\n' >"$tmp/dead.csv"
case_ dead 0.4 "dead time and diodes through a reversal, averaged"
cp "$tmp/dead.ini" "$tmp/zone.ini"
printf 't_s,duty\n0,0.05\n0.2,0.01\n0.35,-0.04\n' >"$tmp/zone.csv"
case_ zone 0.5 "low duty inside the diodes' dead zone (the current held at 0), averaged"
motor zone0 "duty_mode = bipolar" 0 "drive = sign-magnitude" "$dead"
cp "$tmp/zone.csv" "$tmp/zone0.csv"
case_ zone0 0.5 "... with L = 0"
motor coast0 "" 0 "drive = sign-magnitude" "$coast" "V_diode_V = 0.7"
cp "$tmp/coast.csv" "$tmp/coast0.csv"
case_ coast0 0.5 "coasting with L = 0"
motor chop "duty_mode = bipolar" 0.6e-3 "drive = sign-magnitude" "$dead" "current_limit_A = 0.8" \
	"resolve = switching"
printf 't_s,duty\n0,1\n0.02,-0.5\n0.035,0.1\n' >"$tmp/chop.csv"
case_ chop 0.05 "switching at 20 kHz, dead time, the limit chopping each period"
motor lap "" 0.6e-3 "drive = locked-antiphase" "current_limit_A = 0.6"
printf 't_s,duty\n0,1\n0.1,0.5\n0.2,0.2\n' >"$tmp/lap.csv"
case_ lap 0.3 "locked anti-phase, the current held at the limit, averaged"
motor lapsw "" 0.6e-3 "drive = locked-antiphase" "pwm_hz = 10000" "dead_time_s = 2e-6" \
	"V_diode_V = 0.8" "current_limit_A = 0.7" "resolve = switching"
printf 't_s,duty\n0,0.9\n0.02,0.3\n0.035,0.52\n' >"$tmp/lapsw.csv"
case_ lapsw 0.05 "locked anti-phase switching at 10 kHz, dead time, the limit chopping"
# the modes act: the limit is counted, the coasting current is exactly 0
"$hs" sim --motor "$tmp/chop.ini" --dt 1e-3 -T 0.05 --duty-file "$tmp/chop.csv" -o /dev/null 2>"$tmp/err"
grep -q "current limit acted in [1-9][0-9]* of the [0-9]* steps" "$tmp/err"
check "the chopping limit is counted in sim's summary" test $? = 0
test "$(awk -F, 'NR > 1 && $4 == 0' "$tmp/coast.out" | wc -l)" -gt 300
check "a coasting motor's current is exactly 0 once it died" test $? = 0
# the reference tells the bridges apart: the coasting motor's reference
# against a braking motor's trace fails
sed '/zero_duty/d' "$tmp/coast.ini" >"$tmp/brake.ini"
"$hs" sim -q --motor "$tmp/brake.ini" --dt 1e-3 -T 0.5 --duty-file "$tmp/coast.csv" -o "$tmp/brake.out"
/usr/bin/python3 "$src/tests/plant/driver_reference.py" "$tmp/coast.ini" "$tmp/brake.out" "$tmp/coast.csv" 1e-3 >/dev/null
check "... and it refuses a braking trace as a coasting one (exit 1)" test $? = 1
finish
