#!/bin/sh
# The identification round trip: excite -> sim -> identify -> sim, with the
# NRMSE computed here (awk), not by the tool; and the commands' errors.
# usage: test_cli_ident.sh HILSIM
set -u
hs=$1
. "$(dirname "$0")/lib.sh"

check "excite --help" "$hs" excite --help >/dev/null
check "identify --help" "$hs" identify --help >/dev/null
for kind in prbs chirp multisine steps; do
	"$hs" excite --type $kind -T 1 --out "$tmp/$kind.csv"
	check "excite --type $kind writes 1001 rows + header" test "$(wc -l <"$tmp/$kind.csv")" = 1002
done
"$hs" excite --seed 5 -T 1 --out "$tmp/a.csv"
"$hs" excite --seed 5 -T 1 --out "$tmp/b.csv"
"$hs" excite --seed 6 -T 1 --out "$tmp/c.csv"
check "excite: same seed, same profile" cmp -s "$tmp/a.csv" "$tmp/b.csv"
if cmp -s "$tmp/a.csv" "$tmp/c.csv"; then d=0; else d=1; fi
check "excite: another seed, another profile" test $d = 1

# the round trip, on the full re30-48v model (with L) and the encoder's counts
"$hs" excite --type prbs -T 6 --out "$tmp/x.csv"
"$hs" sim -q --motor re30-48v --dt 1e-3 --duration 6 --duty-file "$tmp/x.csv" --out "$tmp/orig.csv"
"$hs" identify --cpr 2000 --out "$tmp/id.ini" "$tmp/orig.csv" >"$tmp/id.txt"
check "identify exits 0" test $? = 0
check "identify reports standard errors and intervals" grep -q "+- .*\[" "$tmp/id.txt"
check "identify reports a validation NRMSE" grep -q "validation: .*NRMSE" "$tmp/id.txt"
# --plot: the fit against the validation rows, drawn
"$hs" identify --cpr 2000 --plot "$tmp/fit.png" "$tmp/orig.csv" >"$tmp/plot.txt"
check "identify --plot exits 0 and says it wrote the plot" grep -q "^wrote $tmp/fit.png" "$tmp/plot.txt"
check "... a PNG" test "$(head -c 8 "$tmp/fit.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a
"$hs" identify --cpr 2000 --plot "$tmp/no/such/dir/fit.png" "$tmp/orig.csv" >/dev/null 2>"$tmp/plot.err"
check "identify --plot into a missing folder: exit 1" test $? = 1
check "... naming it" grep -q -- "--plot $tmp/no/such/dir/fit.png: not written" "$tmp/plot.err"
"$hs" sim -q --motor "$tmp/id.ini" --dt 1e-3 --duration 6 --duty-file "$tmp/x.csv" --out "$tmp/again.csv"
check "sim accepts the identified config" test $? = 0
# NRMSE of speed over the validation segment (the last 30 %, not fitted)
nrmse=$(paste -d, "$tmp/orig.csv" "$tmp/again.csv" | awk -F, 'NR > 1 && $1 >= 4.2 {
	e = $6 - $14; se += e * e; n++; if ($6 > hi || n == 1) hi = $6; if ($6 < lo || n == 1) lo = $6 }
	END { printf "%.5f", sqrt(se / n) / (hi - lo) }')
check "round trip: validation NRMSE $nrmse < 2 %" awk -v v="$nrmse" 'BEGIN { exit !(v < 0.02) }'

# voltage and speed only: three combinations, and no config without R
"$hs" identify --ignore-current --cpr 2000 --out "$tmp/no.ini" "$tmp/orig.csv" >"$tmp/no.txt" 2>"$tmp/no.err"
check "without current, --out is refused (exit 1)" test $? = 1
check "and says what to log or fix" grep -q "log current_A, or give --fix-R" "$tmp/no.err"
check "the three combinations are still reported" grep -q "g = Kt/(R J) .*+-" "$tmp/no.txt"
"$hs" identify --ignore-current --fix-R 2.45 --out "$tmp/r.ini" "$tmp/orig.csv" >/dev/null 2>"$tmp/r.err"
check "a config without the encoder's cpr is refused (exit 2)" test $? = 2
check "and says to give --cpr" grep -q "give --cpr N" "$tmp/r.err"
"$hs" identify --ignore-current --fix-R 2.45 --cpr 2000 --out "$tmp/r.ini" "$tmp/orig.csv" >/dev/null
check "with --fix-R the config is written" test -s "$tmp/r.ini"

# a motor that is not the preset: 12 V, 512 counts. Vbat comes from the
# log's voltage_V / duty, never a default; a barely excited log is refused
printf '[motor]\nR_ohm = 8\nL_H = 0.6e-3\nKt_Nm_per_A = 0.0125\nKe_V_s_per_rad = 0.0125\nVbat_V = 12\nJ_kg_m2 = 1.2e-6\ntau_coulomb_Nm = 2e-4\n[encoder]\ncpr = 512\n' >"$tmp/small.ini"
"$hs" sim -q --motor "$tmp/small.ini" --dt 1e-3 --duration 6 --duty-file "$tmp/x.csv" --out "$tmp/s.csv"
"$hs" identify --cpr 512 --out "$tmp/sid.ini" "$tmp/s.csv" >"$tmp/s.txt"
check "a 12 V log: exit 0" test $? = 0
check "Vbat read from the log" grep -q "Vbat 12 V, from the log" "$tmp/s.txt"
check "and written: Vbat_V = 12, cpr = 512" sh -c "grep -qx 'Vbat_V = 12' '$tmp/sid.ini' && grep -qx 'cpr = 512' '$tmp/sid.ini'"
"$hs" excite --type prbs -T 6 --amplitude 0.0005 --out "$tmp/weak.csv"
"$hs" sim -q --motor "$tmp/small.ini" --dt 1e-3 --duration 6 --duty-file "$tmp/weak.csv" --out "$tmp/w.csv"
"$hs" identify --cpr 512 --out "$tmp/wid.ini" "$tmp/w.csv" >/dev/null 2>"$tmp/w.err"
# (its speed change is noise: the mechanics' fit finds no positive Kt/J;
# before the counts were instrumented it got that far and failed validation)
check "a barely excited log is refused (exit 2)" test $? = 2
check "with the reason" grep -q "cannot identify the mechanics from the current" "$tmp/w.err"
check "and no config" test ! -e "$tmp/wid.ini"

# a config from the exact angle: --cpr gives the config's encoder,
# --angle theta_rad keeps the fit on the logged angle, and the first line
# says which column the fit read
"$hs" identify --cpr 512 --angle theta_rad --out "$tmp/th.ini" "$tmp/s.csv" >"$tmp/th.txt" 2>&1
check "--cpr 512 --angle theta_rad: the first line names the theta_rad column" \
	sh -c "head -1 '$tmp/th.txt' | grep -q 'the angle from its theta_rad column'"
check "... the fit reads the angle" grep -q "speed from theta_rad" "$tmp/th.txt"
check "... and the config gets the encoder" grep -q "^cpr = 512$" "$tmp/th.ini"
"$hs" identify --cpr 512 "$tmp/s.csv" 2>&1 | head -1 >"$tmp/c1.txt"
check "--cpr alone: the first line names the counts column" grep -q "the angle from its counts column at 512" "$tmp/c1.txt"
"$hs" identify --angle counts "$tmp/w.csv" >/dev/null 2>"$tmp/e"
check "--angle counts without --cpr exits 2" test $? = 2
"$hs" identify --angle degrees "$tmp/w.csv" >/dev/null 2>"$tmp/e"
check "--angle degrees exits 2, naming the value" grep -q "angle degrees: must be counts or theta_rad" "$tmp/e"

# bad input
printf 't_s,duty\n0,1\n' >"$tmp/bad.csv"
"$hs" identify "$tmp/bad.csv" 2>"$tmp/e"
check "a log without the columns exits 2" test $? = 2
check "and names the missing column" grep -q "missing column" "$tmp/e"
"$hs" sim -q --duty 0.5 --duration 1 --dt 1e-3 --out "$tmp/const.csv"
"$hs" identify "$tmp/const.csv" 2>"$tmp/e"
check "constant duty exits 2" test $? = 2
check "and says there is no excitation" grep -q "no excitation" "$tmp/e"

"$hs" excite -T 1e5 --dt 1e-3 -o /dev/null 2>"$tmp/big.err"
check "excite refuses 1e8 samples (exit 2)" test $? = 2
check "and says the limit" grep -q "at most 20000000" "$tmp/big.err"
"$hs" excite extra 2>/dev/null
check "excite with an extra argument exits 2" test $? = 2

finish
