#!/bin/sh
# The Python package's figures (bench/bench_python.py) against a build.
# usage: sh bench/python.sh [BUILD]
set -eu
build=$(cd "${1:-build}" && pwd)
HILSIM_LIB=$build PYTHONPATH=$(dirname "$0")/../python /usr/bin/python3 "$(dirname "$0")/bench_python.py" "$build"
