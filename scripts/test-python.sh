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

sh "$src/scripts/python-env.sh" "$build" -q

export HILSIM_LIB="$build"
if [ "$mode" = asan ]; then
	LD_PRELOAD=$(gcc -print-file-name=libasan.so)
	export LD_PRELOAD
	export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
	export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
fi
cd "$src"
if [ "$mode" = normal ] && [ "$build" = "$src/build" ]; then
	# the README's own lines, as written ("From Python"), in a shell of their own
	readme=$(awk '/^## From Python/ { on = 1; next } on && /^```/ { if (in_) exit; in_ = 1; next } in_' README.md)
	echo "test-python: the README's lines:"
	echo "$readme" | sed 's/^/    /'
	(env -u HILSIM_LIB sh -e -c "$readme" >"$build/readme-python.log" 2>&1) || {
		tail -20 "$build/readme-python.log" >&2
		echo "test-python: FAIL: the README's Python lines do not work as written" >&2
		exit 1
	}
	grep -q " passed" "$build/readme-python.log" || {
		echo "test-python: FAIL: the README's pytest line ran no test" >&2
		exit 1
	}
	# plain pytest outside the venv: the hint, not 'fixture hil not found'
	/usr/bin/pytest -q -p no:cacheprovider examples/scenarios >"$build/plain-pytest.log" 2>&1 && {
		echo "test-python: FAIL: plain /usr/bin/pytest ran without the plugin" >&2
		exit 1
	}
	grep -q "hilsim's pytest plugin is not loaded" "$build/plain-pytest.log" || {
		cat "$build/plain-pytest.log" >&2
		echo "test-python: FAIL: plain pytest gave no hint" >&2
		exit 1
	}
	echo "test-python: the README's lines work as written; plain pytest says what to do"
fi
echo "test-python ($mode): pytest on 2 workers against $build/libhilsim.so"
"$env/bin/python" -m pytest -q -n 2 -p no:cacheprovider --junitxml="$build/python-junit.xml" \
	python/tests examples/python examples/scenarios
