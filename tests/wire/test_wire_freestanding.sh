#!/bin/sh
# The wire core (frame codec, COBS, CRC-32) is freestanding: it compiles
# warning-free for a Cortex-M4 with arm-none-eabi-gcc -ffreestanding -Os,
# and needs nothing from outside but <string.h>'s memcpy/memset family.
# scripts/install-deps.sh installs the compiler; without it this fails.
# usage: test_wire_freestanding.sh SOURCE_DIR
set -u
src=$1
. "$src/tests/cli/lib.sh"
cc=arm-none-eabi-gcc
if ! command -v $cc >/dev/null 2>&1; then
	echo "FAIL: $cc not found: run scripts/install-deps.sh (gcc-arm-none-eabi, libnewlib-arm-none-eabi)"
	exit 1
fi
flags="-std=c11 -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffreestanding -Os -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wcast-align"
objs=
for f in "$src"/src/wire/*.c; do
	o=$tmp/$(basename "$f" .c).o
	$cc $flags -I "$src/include" -c "$f" -o "$o" 2>"$tmp/err"
	check "$(basename "$f") compiles for Cortex-M4 without a warning $(head -3 "$tmp/err")" test $? = 0
	objs="$objs $o"
done
arm-none-eabi-ld -r -o "$tmp/wire.o" $objs
check "the core links as one object" test $? = 0
arm-none-eabi-nm -u "$tmp/wire.o" | awk '{print $2}' | sort -u >"$tmp/undef"
extra=$(grep -v -x -E 'mem(cpy|set|move|cmp)' "$tmp/undef" | tr '\n' ' ')
check "it needs only memcpy/memset/memmove/memcmp from outside (also: $extra)" test -z "$extra"
for f in "$src"/src/wire/*.c; do
	check "$(basename "$f") includes only stdint/stddef/stdbool/string (zlib only in the host build)" \
		test -z "$(grep '#include <' "$f" | grep -v -E '<(stdint|stddef|stdbool|string)\.h>' | grep -v '<zlib.h>')"
done
arm-none-eabi-size $objs | sed 's|/tmp/[^ ]*/||'
finish
