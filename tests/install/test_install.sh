#!/bin/sh
# The installed library as a new user meets it: install into a temporary
# prefix, then build C and C++ programs against pkg-config and
# find_package(hilsim), linked shared and static, and run them. Also:
# the shared libraries export hs_ symbols only.
# usage: test_install.sh BUILD_DIR SOURCE_DIR
set -u
build=$1
src=$2
hs=$build/hilsim
. "$src/tests/cli/lib.sh"

prefix=$tmp/prefix
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1
check "cmake --install into a fresh prefix" test $? = 0
libdir=$prefix/lib
[ -d "$libdir" ] || libdir=$(dirname "$(find "$prefix" -name libhilsim.so | head -1)")
for f in libhilsim.so.0 libhilsim.a libhilsim-ecu.so.0 libhilsim-ecu.a pkgconfig/hilsim.pc \
	pkgconfig/hilsim-ecu.pc cmake/hilsim/hilsim-config.cmake; do
	check "installed $f" test -e "$libdir/$f"
done
for part in can pil ident fmi campaign web; do
	f=libhilsim-$part
	for f in $f.so.0 $f.a pkgconfig/hilsim-$part.pc; do
		check "installed $f" test -e "$libdir/$f"
	done
done
check "installed headers" test -f "$prefix/include/hilsim/hil.h" -a -f "$prefix/include/hilsim/ecu.h"
check "the ring (with _Atomic) is not installed" test ! -e "$prefix/include/hilsim/ring.h"
check "no installed header uses _Atomic" test -z "$(grep -l _Atomic "$prefix"/include/hilsim/*.h)"

for lib in libhilsim.so libhilsim-ecu.so libhilsim-can.so libhilsim-pil.so libhilsim-ident.so \
	libhilsim-fmi.so \
	libhilsim-campaign.so \
	libhilsim-web.so; do
	nm -D --defined-only "$libdir/$lib" | awk '{print $3}' >"$tmp/syms"
	check "$lib exports symbols" test -s "$tmp/syms"
	check "$lib exports hs_ symbols only ($(grep -v '^hs_' "$tmp/syms" | head -3 | tr '\n' ' '))" \
		test -z "$(grep -v '^hs_' "$tmp/syms")"
done
check "libhilsim-ecu needs no LAPACK, inih or libcsv" \
	test -z "$(readelf -d "$libdir/libhilsim-ecu.so" | grep -E 'lapack|inih|csv|blas')"

# The core is lean: none of the parts' libraries (libmicrohttpd, nettle,
# LAPACK(E), libzip, libxml2, nor civetweb's mg_) is defined, needed or named
# in it, shared or static; it needs only libc, libm, inih, libcsv and the
# ECU layer.
parts_syms='(MHD_|nettle_|LAPACKE_|[sdcz]ge[a-z]+_|zip_|xml[A-Z]|mg_)'
nm -D "$libdir/libhilsim.so" >"$tmp/core.nm"
nm "$libdir/libhilsim.a" 2>/dev/null >>"$tmp/core.nm"
check "nm of the core names no symbol of the parts' libraries ($(grep -E " $parts_syms" "$tmp/core.nm" | head -3 | tr '\n' ' '))" \
	test -z "$(grep -E " $parts_syms" "$tmp/core.nm")"
check "nm of the core names no PIL symbol: PIL is a part ($(grep -E ' T hs_pil_' "$tmp/core.nm" | head -3 | tr '\n' ' '))" \
	test -z "$(grep -E ' T hs_pil_' "$tmp/core.nm")"
check "nm does see the core's own symbols (the check above has something to look at)" \
	grep -q ' T hs_scenario_run$' "$tmp/core.nm"
needed=$(readelf -d "$libdir/libhilsim.so" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | tr '\n' ' ')
for n in $needed; do
	case $n in
	libhilsim-ecu.so.0 | libinih.so.* | libcsv.so.* | libm.so.* | libc.so.*) ;;
	*) check "libhilsim.so needs $n: only libhilsim-ecu, inih, libcsv, libm and libc" false ;;
	esac
done
check "libhilsim.so needs inih and libcsv ($needed)" sh -c "echo '$needed' | grep -q inih && echo '$needed' | grep -q csv"

export PKG_CONFIG_PATH="$libdir/pkgconfig"
# pkg-config --static for the core: libm, pthreads, inih, libcsv, and the
# ECU layer below it (libhilsim-ecu and the zlib its CRC-32 comes from)
static=$(pkg-config --static --libs hilsim)
for w in $static; do
	case $w in
	-L* | -lhilsim | -lhilsim-ecu | -lm | -lpthread | -linih | -lcsv | -lz) ;;
	*) check "pkg-config --static --libs hilsim names $w ($static)" false ;;
	esac
done
for l in -lm -lpthread -linih -lcsv; do
	check "pkg-config --static --libs hilsim names $l ($static)" sh -c "echo ' $static ' | grep -q -- ' $l '"
done
cc=${CC:-cc}
# C, pkg-config hilsim-ecu, shared
$cc -std=c11 -Wall -Wextra -Werror -o "$tmp/ecu_shared" "$src/tests/install/consumer_ecu.c" \
	$(pkg-config --cflags --libs hilsim-ecu) -Wl,-rpath,"$libdir" 2>"$tmp/cc.err"
check "C program builds with pkg-config hilsim-ecu (shared) $(cat "$tmp/cc.err")" test $? = 0
check "and runs" "$tmp/ecu_shared"
check "and is linked to libhilsim-ecu.so.0" sh -c "ldd '$tmp/ecu_shared' | grep -q libhilsim-ecu.so.0"
# C, pkg-config hilsim-ecu, static: the archive by name, its private deps from --static
$cc -std=c11 -Wall -Wextra -Werror -o "$tmp/ecu_static" "$src/tests/install/consumer_ecu.c" \
	$(pkg-config --cflags hilsim-ecu) \
	$(pkg-config --static --libs hilsim-ecu | sed 's/-lhilsim-ecu/-l:libhilsim-ecu.a/') 2>"$tmp/cc.err"
check "C program builds with pkg-config hilsim-ecu (static) $(cat "$tmp/cc.err")" test $? = 0
check "and runs" "$tmp/ecu_static"
check "and needs no libhilsim .so" sh -c "! ldd '$tmp/ecu_static' | grep -q libhilsim"
# C, pkg-config hilsim (the whole library), shared and static
printf '#include <hilsim/config.h>\nint main(void){hs_motor_params p; hs_err e;\nreturn hs_motor_load("re30-48v", &p, &e) != HS_OK;}\n' >"$tmp/full.c"
$cc -std=c11 -o "$tmp/full_shared" "$tmp/full.c" $(pkg-config --cflags --libs hilsim) -Wl,-rpath,"$libdir"
check "C program builds and runs with pkg-config hilsim (shared)" "$tmp/full_shared"
$cc -std=c11 -o "$tmp/full_static" "$tmp/full.c" $(pkg-config --cflags hilsim) \
	$(pkg-config --static --libs hilsim | sed 's/-lhilsim-ecu/-l:libhilsim-ecu.a/; s/-lhilsim /-l:libhilsim.a /')
check "C program builds and runs with pkg-config hilsim (static)" "$tmp/full_static"

# C++17 and C, find_package(hilsim): shared and static targets
cmake -S "$src/tests/install/cxx" -B "$tmp/cxx" -DCMAKE_PREFIX_PATH="$prefix" \
	-DCMAKE_BUILD_RPATH="$libdir" >"$tmp/cxx.log" 2>&1 && cmake --build "$tmp/cxx" >>"$tmp/cxx.log" 2>&1
rc=$?
[ $rc = 0 ] || tail -20 "$tmp/cxx.log"
check "find_package(hilsim) consumer builds (C++17 and C)" test $rc = 0
for app in app_shared app_static ecu_shared ecu_static; do
	check "find_package consumer $app runs" "$tmp/cxx/$app"
done
check "app_static carries no libhilsim .so" sh -c "! ldd '$tmp/cxx/app_static' | grep -q libhilsim"
check "app_shared uses libhilsim.so.0" sh -c "ldd '$tmp/cxx/app_shared' | grep -q 'libhilsim.so.0'"

# The Python package, as make install puts it beside the libraries: it
# finds the prefix's libhilsim by itself (no HILSIM_LIB), and the pytest
# plugin is registered.
sh "$src/scripts/install-python.sh" "$prefix" >"$tmp/py.log" 2>&1
check "install-python.sh into the prefix $(cat "$tmp/py.log")" test $? = 0
pydir=$(ls -d "$prefix"/lib/python3*/dist-packages)
got=$(cd "$tmp" && env -u HILSIM_LIB PYTHONPATH="$pydir" /usr/bin/python3 -c \
	'import hilsim; print(hilsim.LIB_PATH); print(hilsim.Motor.load("re30-48v").R_ohm)' 2>&1)
check "import hilsim finds the prefix's libhilsim ($got)" sh -c "echo '$got' | grep -q '^$libdir/libhilsim.so'"
check "and loads a preset through it" sh -c "echo '$got' | grep -qx 2.45"
check "the pytest11 entry point is installed" \
	sh -c "cd '$tmp' && PYTHONPATH='$pydir' /usr/bin/python3 -c 'from importlib.metadata import entry_points as e; assert [x for x in e(group=\"pytest11\") if x.name == \"hilsim\"]'"

finish
