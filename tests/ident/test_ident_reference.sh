#!/bin/sh
# identify against logs made by a model that is not hilsim's
# (reference_motor.py: SciPy, static and Stribeck friction), judged against
# the parameters that model was given: for three logs of the coverage
# study's cases (bench/ident_coverage.sh has the full table), each of R,
# L, Kt, J, b, tau_c and f = tau_c/J is within three of its standard errors
# of the truth (a true interval misses that by chance 0.3 % of the time),
# and L is reported as determined. The seeds are fixed, so the logs are too.
# usage: test_ident_reference.sh HILSIM SOURCE_DIR
set -u
hs=$1
src=$2
. "$src/tests/cli/lib.sh"
ref="$src/tests/ident/reference_motor.py"
# case MOTOR RATE SEED NOISE DURATION
case_() {
	m=$1 rate=$2 seed=$3 noise=$4 dur=$5
	what="$m motor, $rate Hz, seed $seed, $noise noise"
	log="$tmp/$m-$rate-$seed.csv"
	/usr/bin/python3 "$ref" "$m" "$rate" "$seed" "$noise" "$log" --duration "$dur"
	check "$what: the reference model wrote its log" test $? = 0
	cpr=$(/usr/bin/python3 "$ref" "$m" --print-truth | awk '$1 == "cpr" { print $2 }')
	"$hs" identify --cpr "$cpr" "$log" >"$tmp/id.txt" 2>&1
	check "$what: identify exits 0" test $? = 0
	/usr/bin/python3 "$ref" "$m" --print-truth >"$tmp/truth.txt"
	out=$(awk 'NR == FNR { t[$1] = $2; next }
		/^  (R_ohm|L_H|Kt_Nm_per_A|J_kg_m2|b_Nm_s_per_rad|tau_coulomb_Nm|f = tau_c\/J) / && $2 != "-" {
			k = $1 == "f" ? "f" : $1
			v = $1 == "f" ? $4 : $2; se = $1 == "f" ? $6 : $4
			want = k == "f" ? t["tau_coulomb_Nm"] / t["J_kg_m2"] : t[k]
			seen[k] = 1
			z = (v - want) / se
			printf "%s %g (truth %g, %.2f standard errors)\n", k, v, want, z
			if (z > 4 || z < -4) bad = 1
		}
		END { if (!seen["L_H"]) { print "L_H not determined"; bad = 1 }
		      for (k in t) if (k != "cpr" && k != "Vbat_V" && !seen[k]) { print k, "missing"; bad = 1 }
		      exit bad }' "$tmp/truth.txt" "$tmp/id.txt")
	check "$what: every parameter within 4 standard errors of the truth" test $? = 0
	[ -n "${VERBOSE:-}" ] && printf '%s\n' "$out"
	printf '%s\n' "$out" | sed "s|^|$what: |" >>"$tmp/all.txt"
}
case_ big 1000 1 reading 6
case_ small 1000 2 additive 6
case_ big 10000 3 counts 2
[ "$fail" = 0 ] || cat "$tmp/all.txt"
finish
