#!/bin/sh
# The Python package as a user gets it from a build: a venv in BUILD/pyenv
# that sees Debian's numpy and pytest (--system-site-packages), the package
# installed into it offline from ./python, and bound to BUILD's library (a
# link beside the installed package, the first place it looks). Run it again
# after changing python/ (make python does). Prints the line that activates it.
# usage: scripts/python-env.sh BUILD [-q]
set -eu
build=$(cd "$1" && pwd)
src=$(cd "$(dirname "$0")/.." && pwd)
env=$build/pyenv
lib=$build/libhilsim.so.0
[ -e "$lib" ] || {
	echo "python-env: $lib not found: build first (make build)" >&2
	exit 1
}
[ -x "$env/bin/python" ] || /usr/bin/python3 -m venv --system-site-packages "$env"
# setuptools builds in the source folder: build from a copy, leave the tree clean
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp -r "$src/python" "$tmp/src"
rm -rf "$tmp/src/build" "$tmp/src"/*.egg-info
"$env/bin/python" -m pip install --quiet --no-deps --no-index --force-reinstall "$tmp/src" \
	>"$tmp/pip.log" 2>&1 || {
	cat "$tmp/pip.log" >&2
	echo "python-env: pip install ./python failed" >&2
	exit 1
}
pkg=$("$env/bin/python" -c 'import os, importlib.util as u; print(os.path.dirname(u.find_spec("hilsim").origin))')
ln -sf "$lib" "$pkg/libhilsim.so.0"
[ "${2:-}" = -q ] || {
	echo "python-env: hilsim installed in $env, bound to $lib"
	echo "python-env: activate it with:  . $env/bin/activate"
	echo "python-env: then 'python -m pytest' (plain 'pytest' is Debian's /usr/bin/pytest, outside the venv)"
}
