#!/bin/sh
# Chart.js against uPlot (what the page ships) on the same live feed: one
# 1 kHz, 4-axis free-run session, headless chromium on CPU 0, the two
# libraries alternated ROUNDS times for SECONDS each (bench/web_charts.mjs).
#   usage: bench/web_charts.sh [BUILD] [ROUNDS] [SECONDS]   (default build 5 8)
set -eu
build=${1:-build}
rounds=${2:-5}
secs=${3:-8}
here=$(dirname "$0")
sh "$here/../scripts/install-deps.sh" --bench # Debian's libjs-chart.js
sh "$here/../scripts/install-npm.sh"
log=$(mktemp)
out=$(mktemp)
total=$((rounds * 2 * (secs + 4) + 10))
"$build/hilsim" run --link udp:127.0.0.1:0 --axes 4 -T "$total" --web 127.0.0.1:0 \
	--priority 80 --affinity 1 --mlockall 2>"$log" &
run=$!
trap 'kill $run $ecu 2>/dev/null; rm -f "$log" "$out"' EXIT
ecu=
for _ in $(seq 1 200); do
	grep -q "live view on" "$log" && break
	sleep 0.05
done
port=$(sed -n 's/.*(port \([0-9]*\)).*/\1/p' "$log" | head -1)
url=$(sed -n 's/.*live view on \([^ ]*\).*/\1/p' "$log" | head -1)
taskset -c 1 chrt -f 80 "$build/hilsim-ecu" --link "udp:127.0.0.1:$port" -T "$total" >/dev/null 2>&1 &
ecu=$!
sleep 1
r=0
while [ $r -lt "$rounds" ]; do
	for lib in chartjs uplot; do
		[ $((r % 2)) = 1 ] && lib=$([ $lib = chartjs ] && echo uplot || echo chartjs)
		taskset -c 0 node "$here/web_charts.mjs" "$url" "$lib" "$secs" | tee -a "$out" >&2
	done
	r=$((r + 1))
done
/usr/bin/python3 - "$out" "$rounds" "$secs" <<'PY'
import json, statistics as st, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
print(f"{sys.argv[2]} rounds of {sys.argv[3]} s each, 1 kHz, 4 axes, 5 charts, chromium headless on CPU 0")
print("| library | frames/s | scripting ms per frame (p50) | chromium CPU % |")
print("|---|---:|---:|---:|")
for lib in ("chartjs", "uplot"):
    xs = [r for r in rows if r["lib"] == lib]
    print(f"| {lib} | {st.median(r['fps'] for r in xs):.1f} | "
          f"{st.median(r['frame_ms_p50'] for r in xs):.1f} | "
          f"{st.median(r['chromium_cpu_pct'] for r in xs):.0f} |")
PY
