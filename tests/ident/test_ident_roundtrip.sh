#!/bin/sh
# The held-out round trip of issue 18 (excite, sim a motor that is not the
# preset, identify), judged against the motor the log was made with: the
# oracle is that config, not anything identify computes. A 12 V, 512-count
# motor with inductance (L/R = 75 us) and both frictions:
#  - clean angle and current at 1 kHz and 10 kHz: every parameter within 5 %
#    (L only where identify says it is resolved: at 10 kHz);
#  - counts only with 1 % Gaussian noise on the current, 1 kHz and 10 kHz
#    (folded): R, Kt, J within 10 %, and b, tau_c said to be barely
#    determined (the log cannot pin them: their intervals hold 0), or else
#    within 10 %: never claimed without that note.
# usage: test_ident_roundtrip.sh HILSIM SOURCE_DIR
set -u
hs=$1
src=$2
. "$src/tests/cli/lib.sh"
cp "$src/tests/ident/small-12v.ini" "$tmp/m.ini"
# within NAME WANT TOL FILE: identify's estimate of NAME (the first number
# on its line) is within TOL (relative) of WANT; prints what it found
within() {
	awk -v k="$1" -v want="$2" -v tol="$3" '$1 == k && !found {
			for (i = 2; i <= NF; i++) if ($i ~ /^-?[0-9.]+(e[-+]?[0-9]+)?$/) { v = $i; found = 1; break } }
		END { if (!found) { print k, "not reported"; exit 1 }
		      d = (v - want) / want; print k, v, "(" d * 100 " %)"; exit !(d <= tol && d >= -tol) }' "$4"
}
# judge NAME WANT TOL FILE WHAT: one check of it
judge() {
	r=$(within "$1" "$2" "$3" "$4")
	check "$5: $r, within $3" test $? = 0
	[ -z "${VERBOSE:-}" ] || echo "$5: $r"
}
for dt in 1e-3 1e-4; do
	"$hs" excite --type prbs -T 6 --dt $dt -o "$tmp/x.csv"
	"$hs" sim -q --motor "$tmp/m.ini" --dt $dt --duration 6 --duty-file "$tmp/x.csv" -o "$tmp/o.csv"
	cut -d, -f1-7 "$tmp/o.csv" >"$tmp/th.csv" # t_s .. theta_rad: the angle, no counts
	"$hs" identify "$tmp/th.csv" >"$tmp/id.txt" 2>&1
	check "clean log at dt $dt: identify exits 0" test $? = 0
	for kv in R_ohm=8 Kt_Nm_per_A=0.0125 J_kg_m2=1.2e-6 b_Nm_s_per_rad=1e-7 tau_coulomb_Nm=2e-4; do
		judge "${kv%%=*}" "${kv#*=}" 0.05 "$tmp/id.txt" "dt $dt"
	done
done
judge L_H 0.6e-3 0.05 "$tmp/id.txt" "at 10 kHz L is resolved"

# counts only, the current with 1 % Gaussian noise (awk's seeded generator, Box-Muller)
"$hs" excite --type prbs -T 6 --dt 1e-3 -o "$tmp/x.csv"
"$hs" sim -q --motor "$tmp/m.ini" --dt 1e-3 --duration 6 --duty-file "$tmp/x.csv" -o "$tmp/o.csv"
awk -F, -v OFS=, -v seed=7 -v rel=0.01 -f "$src/tests/ident/noisy_counts_log.awk" "$tmp/o.csv" >"$tmp/cn.csv"
"$hs" identify --cpr 512 "$tmp/cn.csv" >"$tmp/cn.txt" 2>&1
check "counts with noisy current: identify exits 0" test $? = 0
for kv in R_ohm=8 Kt_Nm_per_A=0.0125 J_kg_m2=1.2e-6; do
	judge "${kv%%=*}" "${kv#*=}" 0.10 "$tmp/cn.txt" counts
done
# the output-error refinement pins the frictions and L from this log too:
# within 10 %, or else said to be barely determined (never claimed without
# that note); L/R = 75 us at 1 kHz is seen in the current's response to the
# rotor's acceleration
for kv in b:b_Nm_s_per_rad=1e-7 tau_c:tau_coulomb_Nm=2e-4 L:L_H=0.6e-3; do
	k=${kv%%:*} kv=${kv#*:}
	grep -q "^  $k: \(barely \|not \)determined by this log" "$tmp/cn.txt" ||
		judge "${kv%%=*}" "${kv#*=}" 0.10 "$tmp/cn.txt" counts
done
check "counts: refined by output error, and saying so" grep -q "^  refined by output error" "$tmp/cn.txt"
# with the motor's L given (a datasheet's) R comes out as well, and the
# config gets that L
"$hs" identify --cpr 512 --fix-L 0.6e-3 -o "$tmp/cnL.ini" "$tmp/cn.csv" >"$tmp/cnL.txt" 2>&1
check "counts with --fix-L: identify exits 0" test $? = 0
judge R_ohm 8 0.0005 "$tmp/cnL.txt" "counts with --fix-L 0.6e-3"
check "... the config gets that L" grep -Eq "^L_H = 0.0006\b" "$tmp/cnL.ini"
# an L = 0 motor, counts and a clean current: the current's difference,
# nearly a combination of the other columns, once stood in for the speed
# without the counts' quantisation, and L came out 7.9 mH "determined"
sed 's/^L_H = .*/L_H = 0/' "$tmp/m.ini" >"$tmp/m0.ini"
"$hs" sim -q --motor "$tmp/m0.ini" --dt 1e-3 --duration 6 --duty-file "$tmp/x.csv" -o "$tmp/o0.csv"
awk -F, -v OFS=, -v seed=7 -v rel=0 -f "$src/tests/ident/noisy_counts_log.awk" "$tmp/o0.csv" >"$tmp/c0.csv"
"$hs" identify --cpr 512 "$tmp/c0.csv" >"$tmp/c0.txt" 2>&1
check "L = 0, counts, clean current: identify exits 0" test $? = 0
check "... and says L is not determined, and what the config takes" grep -q "^  L: not determined by this log.*the config take" "$tmp/c0.txt"
"$hs" identify --cpr 512 -o "$tmp/c0.ini" "$tmp/c0.csv" >/dev/null 2>&1
check "... and its config says so beside L_H" grep -q "^; L: not determined by this log" "$tmp/c0.ini"
judge R_ohm 8 0.001 "$tmp/c0.txt" "L = 0, counts, clean current"
# the same at 10 kHz, where the counts change by a few a step: identify folds
# the log (one row in N, the mean voltage of each N) and says so
"$hs" excite --type prbs -T 6 --dt 1e-4 -o "$tmp/x4.csv"
"$hs" sim -q --motor "$tmp/m.ini" --dt 1e-4 --duration 6 --duty-file "$tmp/x4.csv" -o "$tmp/o4.csv"
awk -F, -v OFS=, -v seed=7 -v rel=0.01 -f "$src/tests/ident/noisy_counts_log.awk" "$tmp/o4.csv" >"$tmp/cn4.csv"
"$hs" identify --cpr 512 "$tmp/cn4.csv" >"$tmp/cn4.txt" 2>&1
check "counts at 10 kHz with noisy current: identify exits 0" test $? = 0
check "... folding the log, and saying so" grep -q "folded to one row in [0-9]* (dt" "$tmp/cn4.txt"
for kv in R_ohm=8 Kt_Nm_per_A=0.0125 J_kg_m2=1.2e-6; do
	judge "${kv%%=*}" "${kv#*=}" 0.10 "$tmp/cn4.txt" "counts at 10 kHz"
done
for k in b tau_c; do
	if ! grep -q "^  $k: barely determined by this log" "$tmp/cn4.txt"; then
		judge "$( [ $k = b ] && echo b_Nm_s_per_rad || echo tau_coulomb_Nm)" \
			"$( [ $k = b ] && echo 1e-7 || echo 2e-4)" 0.10 "$tmp/cn4.txt" "counts at 10 kHz"
	fi
done
# the first-order combinations from counts, no longer biased by differencing
# (they were: the pole +19 %, f negative): g = Kt/(R J), p = (Kt Ke/R + b)/J
judge g 1302.083 0.05 "$tmp/cn.txt" counts
judge p 16.359375 0.05 "$tmp/cn.txt" counts
finish
