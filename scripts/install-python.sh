#!/bin/sh
# Installs the Python package (python/) into PREFIX/lib/pythonX.Y/dist-packages,
# offline, for /usr/bin/python3: there it finds PREFIX's libhilsim (and
# Debian's python3 searches /usr/local/lib/pythonX.Y/dist-packages).
# usage: scripts/install-python.sh PREFIX
set -eu
prefix=$1
src=$(cd "$(dirname "$0")/.." && pwd)
py=/usr/bin/python3
pyver=$($py -c 'import sys; print("python%d.%d" % sys.version_info[:2])')
dest=$prefix/lib/$pyver/dist-packages
# setuptools builds in the source folder: build from a copy, leave the tree clean
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp -r "$src/python" "$tmp/src"
$py -m pip install --quiet --no-deps --no-index --upgrade --target "$dest" "$tmp/src" \
	2>"$tmp/err" || {
	cat "$tmp/err" >&2
	exit 1
}
echo "installed the Python package into $dest"
