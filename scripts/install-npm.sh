#!/bin/sh
# Installs the npm packages, pinned by their package-lock.json files (which
# name no registry), with the machine's Node.js; nothing is done when they
# are there:
#   src/web/page: uPlot, the live view's charts, embedded into libhilsim at
#                 build time (the build needs it)
#   tests/web:    playwright-core, which drives Debian's chromium in the
#                 browser test and the web benchmarks (only with --tests:
#                 make test and make bench ask for it, make demo does not)
# Usage: scripts/install-npm.sh [--tests]
set -eu
root="$(dirname "$0")/.."
dirs=src/web/page:uplot
[ "${1:-}" = "--tests" ] && dirs="$dirs tests/web:playwright-core"
for dir in $dirs; do
	folder=${dir%%:*}
	pkg=${dir#*:}
	if [ -f "$root/$folder/node_modules/$pkg/package.json" ]; then
		continue
	fi
	if ! command -v npm >/dev/null; then
		echo "install-npm: npm (Node.js) not found: $folder needs $pkg" >&2
		exit 1
	fi
	(cd "$root/$folder" && npm ci --no-audit --no-fund --loglevel=error)
	echo "install-npm: installed $pkg in $folder"
done
