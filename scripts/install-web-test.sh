#!/bin/sh
# Installs the browser test's npm packages (playwright-core, and uplot for
# bench/web.sh's chart comparison; pinned in
# tests/web/package-lock.json, which names no registry) with the machine's
# Node.js; nothing is done when it is there. It drives Debian's chromium
# (scripts/install-deps.sh installs that).
set -eu
cd "$(dirname "$0")/../tests/web"
if [ -f node_modules/playwright-core/package.json ] && [ -f node_modules/uplot/package.json ]; then
	exit 0
fi
if ! command -v npm >/dev/null; then
	echo "install-web-test: npm (Node.js) not found: the browser test needs it" >&2
	exit 1
fi
npm ci --no-audit --no-fund --loglevel=error
echo "install-web-test: installed playwright-core"
