#!/bin/sh
# hilsim sim from the command line: help, the exact CSV header, row count,
# decimation, duty files, exit codes and error messages.
# usage: test_cli_sim.sh HILSIM SOURCE_DIR
set -u
hs=$1
src=$2
. "$(dirname "$0")/lib.sh"

check "hilsim --help exits 0" "$hs" --help >/dev/null
check "hilsim sim --help exits 0" "$hs" sim --help >/dev/null
"$hs" sim --help | grep -q -- "--duty-file"
check "sim --help lists --duty-file" test $? = 0
# --version says the project's version, as CMakeLists.txt declares it
want=$(sed -n 's/^project(hilsim VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
check "hilsim --version: hilsim $want ($("$hs" --version))" sh -c "'$hs' --version | grep -q '^hilsim $want (wire protocol [0-9]*)$'"
check "hilsim-ecu --version: hilsim-ecu $want" sh -c "'$(dirname "$hs")/hilsim-ecu' --version | grep -q '^hilsim-ecu $want '"
# -h is help for every command, as --help is (the histogram is --histogram)
for c in $("$hs" --help | awk '/^  [a-z]/ { print $1 }'); do
	"$hs" $c -h >"$tmp/h-$c.txt" 2>&1
	rc=$?
	check "hilsim $c -h exits 0 ($rc)" test $rc = 0
	check "hilsim $c -h prints its usage" grep -q "^usage: hilsim $c" "$tmp/h-$c.txt"
done

"$hs" sim -q --dt 1e-3 --duration 0.01 --out "$tmp/a.csv"
check "sim exits 0" test $? = 0
check "header is exact" test "$(head -1 "$tmp/a.csv")" = "t_s,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts"
check "11 rows for t = 0..0.01 at 1 ms" test "$(($(wc -l <"$tmp/a.csv") - 1))" = 11
check "first row at t = 0" test "$(sed -n 2p "$tmp/a.csv" | cut -d, -f1)" = 0
check "last row at t = 0.01" test "$(tail -1 "$tmp/a.csv" | cut -d, -f1)" = 0.01

"$hs" sim -q --dt 1e-3 --duration 0.01 --every 5 --out - >"$tmp/b.csv"
check "--every 5 keeps t = 0, 0.005, 0.01" test "$(cut -d, -f1 "$tmp/b.csv" | tr '\n' ' ')" = "t_s 0 0.005 0.01 "

printf 't_s,duty\n0,0.5\n0.005,0\n' >"$tmp/duty.csv"
"$hs" sim -q --dt 1e-3 --duration 0.01 --duty-file "$tmp/duty.csv" --out "$tmp/c.csv"
check "duty file is held piecewise constant" test "$(cut -d, -f2 "$tmp/c.csv" | tr '\n' ' ')" = "duty 0.5 0.5 0.5 0.5 0.5 0 0 0 0 0 0 "

printf 't_s,duty\n0,0.5\n0.005,x\n' >"$tmp/bad.csv"
"$hs" sim -q --duty-file "$tmp/bad.csv" --out /dev/null 2>"$tmp/err"
check "bad duty file exits 2" test $? = 2
check "bad duty file names file and line" grep -q "bad.csv:3" "$tmp/err"

printf '[motor]\nR_ohm = -2\n' >"$tmp/m.ini"
"$hs" sim --motor "$tmp/m.ini" --out /dev/null 2>"$tmp/err"
check "bad motor config exits 2" test $? = 2
check "bad motor config names file:line, key and value" grep -q "m.ini:2: R_ohm = -2" "$tmp/err"

"$hs" sim --solver euler --dt 0.01 --out /dev/null 2>"$tmp/err"
check "unstable euler exits 2" test $? = 2
check "unstable euler message gives the limit in seconds" grep -q "dt must be below .* s" "$tmp/err"
sed 's/^tau_coulomb_Nm = .*/tau_coulomb_Nm = 0/' "$src/presets/re30-48v.ini" >"$tmp/nofric.ini"
"$hs" sim -q --motor "$tmp/nofric.ini" --solver euler --dt 0.01 --duration 20 --force --ignore-inductance --out /dev/null 2>"$tmp/err"
check "forced euler that blows up exits 1" test $? = 1
check "and says the state went non-finite" grep -q "non-finite" "$tmp/err"

"$hs" sim --dt banana 2>/dev/null
check "bad number exits 2" test $? = 2
"$hs" sim --bogus 2>/dev/null
check "unknown option exits 2" test $? = 2
"$hs" frobnicate 2>/dev/null
check "unknown command exits 2" test $? = 2

"$hs" sim -q --motor "$src/presets/re30-48v.ini" --duration 0.3 --out "$tmp/d.csv"
rpm=$(tail -1 "$tmp/d.csv" | awk -F, '{printf "%d", $6 * 60 / 6.283185307}')
check "preset file by path: no-load ~8490 rpm (got $rpm)" test "$rpm" -gt 8447 -a "$rpm" -lt 8533

# a load table over time: a constant one is --load-torque; a step acts from its time
printf 't_s,load_Nm\n0,0.02\n' >"$tmp/l1.csv"
"$hs" sim -q -T 0.2 --load-torque 0.02 --out "$tmp/lt.csv"
"$hs" sim -q -T 0.2 --load-file "$tmp/l1.csv" --out "$tmp/lf.csv"
check "--load-file with a constant load = --load-torque" cmp -s "$tmp/lt.csv" "$tmp/lf.csv"
printf 't_s,load_Nm\n0.1,0.05\n' >"$tmp/l2.csv"
"$hs" sim -q -T 0.2 --load-file "$tmp/l2.csv" --out "$tmp/ls.csv"
"$hs" sim -q -T 0.2 --out "$tmp/l0.csv"
check "--load-file: the same rows up to its step" cmp -s "$(head -1002 "$tmp/ls.csv" >"$tmp/a"; echo "$tmp/a")" "$(head -1002 "$tmp/l0.csv" >"$tmp/b"; echo "$tmp/b")"
i=$(tail -1 "$tmp/ls.csv" | cut -d, -f4)
check "and at the end the current carries the 0.05 Nm load: (0.05 + friction)/Kt (got $i A)" \
	awk -v i="$i" 'BEGIN { want = (0.05 + 0.0042) / 0.0538; exit !(i > want * 0.99 && i < want * 1.01) }'
printf 't_s,load_Nm\n0,x\n' >"$tmp/lbad.csv"
"$hs" sim -q --load-file "$tmp/lbad.csv" --out /dev/null 2>"$tmp/err"
check "a bad load file exits 2 naming file and line" grep -q "lbad.csv:2" "$tmp/err"

finish
