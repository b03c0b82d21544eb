#!/bin/sh
# What hilsim's deterministic paths write, as one line per file: its
# SHA-256 and a name (part/file). Two commits that should behave the same
# (a refactoring: issue "one bench, many endpoints") give the same lines:
#   sh tests/golden/behaviour.sh build >before.txt     (at the old commit)
#   sh tests/golden/behaviour.sh build >after.txt      (at the new one)
#   diff before.txt after.txt                          (no output: the same)
# The parts: the lockstep example scenarios (trace, ECU log, summary); hilsim
# sim with each solver, a thermal motor, duty and load profiles; a lockstep
# session over UDP with hilsim-ecu (trace, the record less its receive
# times, the ECU's log) and its replay; the exported motor FMU as the plant, through the helper and in
# process. With "can" as the third argument only the CAN part runs (a
# lockstep session over CAN, as the UDP one), which needs SocketCAN:
#   scripts/uml-can.sh sh tests/golden/behaviour.sh build . can >>after.txt
# (User-Mode Linux mounts the host read-only: everything goes to TMPDIR and
# only the lines come out). The host parts are not run there: User-Mode
# Linux is slow enough that hilsim-ecu's 20 ms wait for its first reply
# fails the lockstep scenarios. Free-run and PIL runs are not deterministic and
# are not here. Exit 1 if a command failed (said on stderr).
#   usage: sh tests/golden/behaviour.sh BUILD [SRC] [can]
set -u
build=$(cd "${1:?usage: behaviour.sh BUILD [SRC] [can]}" && pwd)
src=$(cd "${2:-$(dirname "$0")/../..}" && pwd)
with_can=${3:-}
hs=$build/hilsim
ecu=$build/hilsim-ecu
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
bad=0
say() { echo "behaviour.sh: $*" >&2; }
run() { # WHAT CMD...: runs CMD, says it when it fails
	what=$1
	shift
	"$@" >"$tmp/out.txt" 2>&1 || {
		say "$what failed ($*): $(tail -3 "$tmp/out.txt")"
		bad=1
	}
}
sums() { # PART DIR FILE...: the lines for DIR's files
	part=$1 dir=$2
	shift 2
	for f in "$@"; do
		if [ -f "$dir/$f" ]; then
			echo "$(sha256sum <"$dir/$f" | cut -c1-64)  $part/$f"
		else
			echo "missing  $part/$f"
		fi
	done
}

# A lockstep session: trace, record, the ECU's log, the replay.
session() { # NAME LINK SERVER-ARGS... -- ECU-ARGS...
	name=$1 link=$2
	shift 2
	sargs= eargs= side=s
	for a in "$@"; do
		if [ "$a" = -- ]; then side=e; continue; fi
		if [ $side = s ]; then sargs="$sargs $a"; else eargs="$eargs $a"; fi
	done
	# shellcheck disable=SC2086 # the words are the test's own
	timeout 120 "$hs" run --mode lockstep --link "$link" --exit-after-idle 0.5 --trace "$tmp/$name.csv" \
		--record "$tmp/$name.rec" $sargs 2>"$tmp/$name.srv" &
	srv=$!
	port=
	case $link in udp:*:0)
		for _ in $(seq 200); do
			port=$(sed -n 's/.*(port \([0-9]*\)).*/\1/p' "$tmp/$name.srv" | head -1)
			[ -n "$port" ] && break
			sleep 0.05
		done
		link=${link%:0}:$port
		;;
	*) sleep 1 ;;
	esac
	# shellcheck disable=SC2086
	run "$name: hilsim-ecu" "$ecu" -q --link "$link" --lockstep --log "$tmp/$name.ecu.csv" $eargs
	wait $srv || {
		say "$name: hilsim run failed: $(tail -3 "$tmp/$name.srv")"
		bad=1
	}
	run "$name: replay" "$hs" replay -q "$tmp/$name.rec" -o "$tmp/$name.replay.csv"
	# the record less what the host's clock put in it: each command's
	# receive time (its second field) and the end line's CRC over them
	awk -F, -v OFS=, '/^#/ { print; next } /^end,/ { $2 = "T"; $4 = "CRC"; print; next } { $2 = "T"; print }' \
		"$tmp/$name.rec" >"$tmp/$name.rec.untimed"
	# over CAN the reference ECU's own log is not kept: under load (stress-ng
	# --cpu 2 beside User-Mode Linux) it differed while the plant's side did not
	ecu_log=$name.ecu.csv
	[ "${link%%:*}" = can ] && ecu_log=
	sums "session/$name" "$tmp" "$name.csv" "$name.rec.untimed" $ecu_log "$name.replay.csv"
}
host_parts() {
# ---- the example scenarios that run in lockstep ----
for ini in "$src"/examples/scenarios/*.ini; do
	grep -q '^mode = lockstep' "$ini" || continue
	n=$(basename "$ini" .ini)
	run "test $n" "$hs" test -q --no-plot -o "$tmp/ex" "$ini"
	# the summary names the scenario's file: the source tree's place is not behaviour
	sed "s|$src/|SRC/|g" "$tmp/ex/$n/summary.txt" >"$tmp/ex/$n/summary.src.txt"
	sums "examples/$n" "$tmp/ex/$n" trace.csv ecu.csv summary.src.txt
done

# ---- hilsim sim ----
printf 't_s,duty\n0,0\n0.01,0.8\n0.05,-0.3\n0.08,1\n' >"$tmp/duty.csv"
printf 't_s,load_Nm\n0,0\n0.03,0.02\n0.06,0.05\n' >"$tmp/load.csv"
for solver in zoh backward-euler euler; do
	run "sim $solver" "$hs" sim -q --solver "$solver" --dt 1e-4 -T 0.1 -o "$tmp/sim_$solver.csv"
	sums sim "$tmp" "sim_$solver.csv"
done
run "sim profiles" "$hs" sim -q --duty-file "$tmp/duty.csv" --load-file "$tmp/load.csv" -T 0.1 -o "$tmp/sim_profiles.csv"
run "sim thermal" "$hs" sim -q -m re30-48v-thermal -T 0.2 -o "$tmp/sim_thermal.csv"
sums sim "$tmp" sim_profiles.csv sim_thermal.csv

# ---- a lockstep session over UDP, its record and its replay ----
session udp udp:127.0.0.1:0 -- -T 0.4 -s "0=0,0.05=2000,0.25=-1000"
session udp_2axes udp:127.0.0.1:0 --axes 2 -- -T 0.3 -s "0=0,0.05=3000"

# ---- the exported motor FMU as the plant ----
run "fmu export" "$hs" fmu --dt 1e-4 -o "$tmp/motor.fmu"
for mode in helper in-process; do
	run "fmu $mode" "$hs" sim -q --plant "$tmp/motor.fmu" --map "$src/examples/fmi/motor-map.ini" \
		"--fmu-$mode" --dt 1e-4 -T 0.05 -o "$tmp/fmu_$mode.csv"
	sums fmu "$tmp" "fmu_$mode.csv"
done

}

if [ "$with_can" = can ]; then # ---- CAN, in lockstep (inside scripts/uml-can.sh) ----
	D="--dbc $src/examples/can/motor.dbc --map $src/examples/can/motor-map.ini"
	# shellcheck disable=SC2086
	session can can:vcan0 $D -- $D -T 0.4 -s "0=0,0.05=2000"
else
	host_parts
fi
exit $bad
