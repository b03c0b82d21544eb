#!/bin/sh
# Installs the Debian packages hilsim needs to build, test and run its demo.
# Only packages that are missing are installed; nothing is done when all are there.
# Usage: scripts/install-deps.sh [--bench]   (--bench adds rt-tests, stress-ng, libjs-chart.js)
set -eu

# gcc-arm-none-eabi + libnewlib-arm-none-eabi: the PIL firmware and the wire core's
# Cortex-M build test; qemu-system-arm: runs the firmware (PIL); parallel, slurm-wlm,
# munge: campaign engines (tests/campaign); python3-junitparser: reads the merged JUnit;
# g++: the C++17 header and consumer tests; clang-format: the format check.
# python3-*: the Python package (numpy), its build offline (pip, setuptools, wheel,
# venv), Trace.plot (matplotlib) and its tests (pytest, pytest-xdist for two workers). user-mode-linux, kmod,
# iproute2, can-utils: a kernel with SocketCAN for the CAN tests (scripts/uml-can.sh);
# python3-canmatrix: the independent DBC packing the tests compare against.
# libzip-dev, libxml2-dev: FMU import and export (zip, modelDescription.xml);
# libxml2-utils: xmllint, the tests' well-formedness check of the export;
# gcc-aarch64-linux-gnu, libc6-dev-arm64-cross: the FMU's aarch64-linux binary;
# python3-scipy: the event-located friction reference (tests/plant).
# libmicrohttpd-dev: the web view's HTTP server; nettle-dev: SHA-1 and base64 for the
# feed's WebSocket handshake (its charts are uPlot, from npm: scripts/install-npm.sh); python3-websockets: the tests' independent feed client;
# chromium: the tests' real browser, driven by playwright-core with the machine's Node.js
# (scripts/install-npm.sh installs it from npm's registry).
pkgs="cmake make gcc g++ clang clang-format pkg-config libinih-dev libcmocka-dev libcsv-dev libjansson-dev liblapacke-dev
zlib1g-dev gnuplot-nox gcc-arm-none-eabi libnewlib-arm-none-eabi binutils qemu-system-arm
parallel slurm-wlm munge python3-junitparser
python3-numpy python3-pytest python3-pytest-xdist python3-pip python3-setuptools python3-wheel
python3-venv python3-matplotlib
user-mode-linux kmod iproute2 can-utils python3-canmatrix
libzip-dev libxml2-dev libxml2-utils gcc-aarch64-linux-gnu libc6-dev-arm64-cross python3-scipy
libmicrohttpd-dev nettle-dev python3-websockets chromium"
if [ "${1:-}" = "--bench" ]; then
	pkgs="$pkgs rt-tests stress-ng libjs-chart.js" # Chart.js: bench/web_charts.sh's other library
fi

# The cheap check first: one dpkg-query for every package.
# shellcheck disable=SC2086
installed=" $(dpkg-query -W -f='${db:Status-Abbrev}|${Package}\n' $pkgs 2>/dev/null |
	awk -F'|' '$1 ~ /^ii/ { printf "%s ", $2 }') "
missing=""
for p in $pkgs; do
	case "$installed" in
	*" $p "*) ;;
	*) missing="$missing $p" ;;
	esac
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
