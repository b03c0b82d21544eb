#!/bin/sh
# The layer check (scripts/check_layers.py, which every build runs) on a
# copy of the tree: clean as it is, and failing, with the file, the line and
# both layers, on each kind of fault put into the copy.
# usage: test_layers.sh SOURCE_DIR
set -u
src=$1
. "$src/tests/cli/lib.sh"
py=/usr/bin/python3

copy=$tmp/tree
mkdir -p "$copy"
(cd "$src" && tar cf - --exclude=node_modules src include ecu docs scripts/check_layers.py) | tar xf - -C "$copy"
check "the tree as it is passes" $py "$copy/scripts/check_layers.py" "$copy"

# an upward include: the plant includes the cycle
cp "$copy/src/plant/hs_encoder.c" "$tmp/keep.c"
sed -i '1i #include "hilsim/hil.h"' "$copy/src/plant/hs_encoder.c"
$py "$copy/scripts/check_layers.py" "$copy" 2>"$tmp/err"
check "an upward include fails" test $? = 1
check "... naming the file, the line and the layers ($(cat "$tmp/err"))" \
	grep -q 'src/plant/hs_encoder.c:1: #include "hilsim/hil.h": layer plant may not include layer hil' "$tmp/err"
cp "$tmp/keep.c" "$copy/src/plant/hs_encoder.c"

# a relative include across folders counts the same
sed -i '1i #include "../scenario/hs_faults.h"' "$copy/src/plant/hs_encoder.c"
touch "$copy/src/scenario/hs_faults.h"
$py "$copy/scripts/check_layers.py" "$copy" 2>"$tmp/err"
check "a relative include upward fails ($(cat "$tmp/err"))" grep -q 'layer plant may not include layer scenario' "$tmp/err"
cp "$tmp/keep.c" "$copy/src/plant/hs_encoder.c"
rm "$copy/src/scenario/hs_faults.h"

# a new file no layer claims
touch "$copy/src/newdir_x.c"
$py "$copy/scripts/check_layers.py" "$copy" 2>"$tmp/err"
check "a file no layer claims fails ($(cat "$tmp/err"))" grep -q 'src/newdir_x.c: claimed by 0 layers' "$tmp/err"
rm "$copy/src/newdir_x.c"

# the docs' picture out of step with the table
sed -i 's/^plant       uses base$/plant       uses base, rt/' "$copy/docs/architecture.md"
$py "$copy/scripts/check_layers.py" "$copy" 2>"$tmp/err"
check "docs/architecture.md's layers block out of step fails" grep -q "its layers block is not what" "$tmp/err"

check "--help exits 0" sh -c "$py $copy/scripts/check_layers.py --help >/dev/null"
finish
