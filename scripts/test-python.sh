#!/bin/sh
# The Python package as a user installs it, then its tests: pip installs
# ./python offline into a venv that sees Debian's numpy and pytest, and
# pytest runs the package's tests, examples/python and the INI scenarios
# (as pytest items) on two workers, against the libhilsim of BUILD.
# usage: scripts/test-python.sh BUILD [asan]
#   asan: BUILD is the ASan+UBSan build; the sanitizer runtime is preloaded
#   into the interpreter (it must come first), leak checks off (CPython
#   keeps its allocations to the end by design).
set -eu
build=$(cd "$1" && pwd)
mode=${2:-normal}
src=$(cd "$(dirname "$0")/.." && pwd)
py=/usr/bin/python3
env=$build/pyenv

[ -x "$env/bin/python" ] || $py -m venv --system-site-packages "$env"
# setuptools builds in the source folder: build from a copy, leave the tree clean
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp -r "$src/python" "$tmp/src"
"$env/bin/python" -m pip install --quiet --no-deps --no-index --force-reinstall "$tmp/src" \
	>"$tmp/pip.log" 2>&1 || {
	cat "$tmp/pip.log" >&2
	echo "test-python: pip install ./python failed" >&2
	exit 1
}

export HILSIM_LIB="$build"
if [ "$mode" = asan ]; then
	LD_PRELOAD=$(gcc -print-file-name=libasan.so)
	export LD_PRELOAD
	export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
	export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
fi
cd "$src"
echo "test-python ($mode): pytest on 2 workers against $build/libhilsim.so"
"$env/bin/python" -m pytest -q -n 2 -p no:cacheprovider --junitxml="$build/python-junit.xml" \
	python/tests examples/python examples/scenarios
