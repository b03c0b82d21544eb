#!/bin/sh
# Every public header compiles on its own, as C11 (pedantic) and as C++17.
# usage: test_headers.sh SOURCE_DIR
set -u
src=$1
. "$src/tests/cli/lib.sh"
for h in "$src"/include/hilsim/*.h; do
	name=hilsim/$(basename "$h")
	printf '#include "%s"\n#include "%s"\ntypedef int hs_header_test;\n' "$name" "$name" >"$tmp/t.c"
	cp "$tmp/t.c" "$tmp/t.cpp"
	${CC:-cc} -std=c11 -pedantic -Wall -Wextra -Werror -fsyntax-only -I "$src/include" "$tmp/t.c" 2>"$tmp/e"
	check "$name alone as C11 $(head -3 "$tmp/e")" test $? = 0
	${CXX:-c++} -std=c++17 -pedantic -Wall -Wextra -Werror -fsyntax-only -I "$src/include" "$tmp/t.cpp" 2>"$tmp/e"
	check "$name alone as C++17 $(head -3 "$tmp/e")" test $? = 0
done
finish
