#!/bin/sh
# bench_step of this tree against another revision's, alternated run by run
# (the VM's drift hits both alike): the medians of the "zoh" row over N
# pairs, and the median of the pairs' ratios (this / REV).
# usage: sh bench/step_against.sh REV [BUILD] [N]   (default build, 9)
set -eu
rev=$1
build=$(cd "${2:-build}" && pwd)
n=${3:-9}
root=$(cd "$(dirname "$0")/.." && pwd)
wt=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$wt/src" >/dev/null 2>&1; rm -rf "$wt"' EXIT
git -C "$root" worktree add -q --detach "$wt/src" "$rev"
# the web page's npm packages are not in git: the revision's build needs
# them (a revision from before the web page has no folder for them)
if [ -d "$root/src/web/page/node_modules" ] && [ -d "$wt/src/src/web/page" ]; then
	ln -s "$root/src/web/page/node_modules" "$wt/src/src/web/page/node_modules"
fi
cmake -S "$wt/src" -B "$wt/b" -DHS_BUILD_TESTS=OFF >/dev/null
cmake --build "$wt/b" --target bench_step -j 2 >/dev/null
for k in $(seq 1 "$n"); do
	"$build/bench_step" | awk '/^zoh  /{print "this", $2, $3, $4}'
	"$wt/b/bench_step" | awk '/^zoh  /{print "rev", $2, $3, $4}'
done | /usr/bin/python3 -c '
import statistics as st, sys
rows = [l.split() for l in sys.stdin]
a = [list(map(float, r[1:])) for r in rows if r[0] == "this"]
b = [list(map(float, r[1:])) for r in rows if r[0] == "rev"]
for i, name in enumerate(["1 axis", "16 axes", "1024 axes"]):
    print("%-9s %s %.2f ns, this %.2f ns, this/rev %.3f (median of %d paired ratios)" % (
        name, sys.argv[1], st.median(x[i] for x in b), st.median(x[i] for x in a),
        st.median(x[i] / y[i] for x, y in zip(a, b)), len(a)))' "$rev"
