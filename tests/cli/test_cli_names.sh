#!/bin/sh
# Hostile output folder names reach no shell, gnuplot command or QEMU
# property: `hilsim test`, `demo` and `pil` write their files and plots
# into a folder whose name holds $(), backquotes, ;, quotes, a space, %,
# commas, a backslash and newlines that would end a gnuplot command; no
# command named in it runs (each would create a file pwned*). The same
# names through the three campaign engines: tests/campaign/test_campaign.sh.
# usage: test_cli_names.sh HILSIM FIRMWARE_DIR SOURCE_DIR
set -u
hs=$1
fwdir=$2
src=$3
. "$src/tests/cli/lib.sh"
. "$src/tests/cli/names.sh"
cd "$tmp" || exit 1

# nothing ran: no pwned* file in the folder the commands ran in, or below it
none_ran() { test -z "$(find "$tmp" -name 'pwned*' | head -1)"; }

i=0
for dir in "$hostile1" "$hostile2" "$hostile3"; do
	i=$((i + 1))
	"$hs" test -q -o "$tmp/$dir" "$src/examples/scenarios/two-axes.ini" >"$tmp/test$i.out" 2>&1
	check "test -o hostile name $i: exit 0 ($(tail -1 "$tmp/test$i.out"))" test $? = 0
	check "test -o hostile name $i: the plot was drawn" test -s "$tmp/$dir/two-axes/plot.png"
	check "test -o hostile name $i: no command in the name ran" none_ran
done

# the demo: real time, so its verdict is not judged here, only its files
"$hs" demo -o "$tmp/$hostile1" >"$tmp/demo.out" 2>&1
check "demo -o hostile name: the trace and the plot ($(tail -1 "$tmp/demo.out"))" \
	test -s "$tmp/$hostile1/trace.csv" -a -s "$tmp/$hostile1/demo.png"
check "demo -o hostile name: no command in the name ran" none_ran

# PIL: the folder is in QEMU's -device loader,file= (a comma would start a
# property) and in the plot
"$hs" pil -o "$tmp/$hostile2" -s "0=0,0.1=3000,0.3=3000" --no-compare \
	"$fwdir/hilsim-fw.elf" >"$tmp/pil.out" 2>&1
check "pil -o hostile name: QEMU took the parameter block ($(grep -m1 -i 'qemu-system-arm:' "$tmp/pil.out"))" \
	grep -q "^hilsim-fw: done:" "$tmp/$hostile2/console.log"
check "pil -o hostile name: the plot was drawn" test -s "$tmp/$hostile2/pil.png"
check "pil -o hostile name: no command in the name ran" none_ran
finish
