#!/bin/sh
# Installs the Debian packages hilsim needs to build, test and run its demo.
# Only packages that are missing are installed; nothing is done when all are there.
# Usage: scripts/install-deps.sh [--bench]   (--bench adds rt-tests and stress-ng)
set -eu

pkgs="cmake make gcc clang pkg-config libinih-dev libcmocka-dev libcsv-dev liblapacke-dev zlib1g-dev gnuplot-nox"
if [ "${1:-}" = "--bench" ]; then
	pkgs="$pkgs rt-tests stress-ng"
fi

missing=""
for p in $pkgs; do
	if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
		missing="$missing $p"
	fi
done

if [ -z "$missing" ]; then
	exit 0
fi

echo "install-deps: missing Debian packages:$missing"
if [ "$(id -u)" != 0 ]; then
	echo "install-deps: not root; run: sudo apt-get install$missing" >&2
	exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing >/dev/null
echo "install-deps: installed:$missing"
