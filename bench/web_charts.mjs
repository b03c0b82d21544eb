// Chart.js (Debian's libjs-chart.js) against uPlot (npm, what the page
// ships) on the same live feed: one harness, the same six charts of the same
// size, the same data (the last 10 s of every axis, min/max per pixel
// column), drawn once per batch, in Debian's chromium (headless, on CPU 0
// when the caller pins it). Prints one JSON line: frames drawn, frames/s,
// the median frame's scripting time, and chromium's CPU over the run.
// usage: node web_charts.mjs URL chartjs|uplot SECONDS
import { readFileSync, readdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const mods = join(here, '..', 'tests', 'web', 'node_modules');
const uplot = join(here, '..', 'src', 'web', 'page', 'node_modules', 'uplot', 'dist');
const require = createRequire(join(mods, 'x.js'));
const { chromium } = require('playwright-core');
const [url, lib, secs] = process.argv.slice(2);
const seconds = Number(secs);

const tick = 100; // USER_HZ on Linux
function chromiumCpu() {
  let s = 0;
  for (const p of readdirSync('/proc')) {
    if (!/^\d+$/.test(p)) continue;
    try {
      const t = readFileSync(`/proc/${p}/stat`, 'utf8');
      if (!t.slice(t.indexOf('(') + 1, t.lastIndexOf(')')).includes('chrom')) continue;
      const f = t.slice(t.lastIndexOf(')') + 2).split(' ');
      s += (Number(f[11]) + Number(f[12])) / tick;
    } catch { /* gone */ }
  }
  return s;
}

const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'] });
const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
await page.goto(url + 'api/info'); // the server's origin, without the page's own script
await page.setContent('<div id="g"></div>');
if (lib === 'uplot') {
  await page.addStyleTag({ path: join(uplot, 'uPlot.min.css') });
  await page.addScriptTag({ path: join(uplot, 'uPlot.iife.min.js') });
} else {
  await page.addScriptTag({ path: '/usr/share/javascript/chart.js/chart.min.js' });
}
const cpu0 = chromiumCpu(), t0 = Date.now();
const out = await page.evaluate(async ({ lib, seconds, origin }) => {
  const info = await (await fetch('/api/info')).json();
  const A = info.axes, WIN = 10, W = 500, H = 170;
  const cap = Math.ceil(WIN / info.dt_s) + 64;
  const series = ['rpm', 'duty', 'cur', 'counts', 'lat', 'slack'];
  const ring = () => ({ t: new Float64Array(cap), v: new Float64Array(cap), head: 0, len: 0 });
  const rings = [0, 1, 2, 3].map(() => Array.from({ length: A }, ring)); // 4 charts x axes
  const timing = [ring(), ring()];
  const put = (r, t, v) => { r.t[r.head] = t; r.v[r.head] = v; r.head = (r.head + 1) % cap; if (r.len < cap) r.len++; };
  const decimate = (r, t0, t1) => { // min and max of each pixel column, as the page does
    const xs = [], ys = [], w = (t1 - t0) / W, f = (r.head - r.len + cap) % cap;
    let col = -1, mn = 0, mx = 0;
    for (let i = 0; i < r.len; i++) {
      const k = (f + i) % cap, t = r.t[k];
      if (t < t0) continue;
      const c = Math.floor((t - t0) / w), v = r.v[k];
      if (c !== col) { if (col >= 0) { xs.push(t0 + col * w, t0 + (col + 0.5) * w); ys.push(mn, mx); } col = c; mn = mx = v; }
      else { if (v < mn) mn = v; if (v > mx) mx = v; }
    }
    if (col >= 0) { xs.push(t0 + col * w, t0 + (col + 0.5) * w); ys.push(mn, mx); }
    return [xs, ys];
  };
  const g = document.getElementById('g');
  g.style.cssText = 'display:grid;grid-template-columns:1fr 1fr;width:1060px;gap:8px';
  const charts = [];
  for (let c = 0; c < 5; c++) {
    const box = document.createElement('div');
    box.style.cssText = `position:relative;width:${W + 20}px;height:${H + 20}px`;
    g.appendChild(box);
    const n = c < 4 ? A : 2;
    if (lib === 'uplot') {
      const s = [{}].concat(Array.from({ length: n }, (_, k) => ({ stroke: ['#1565c0', '#c62828', '#2e7d32', '#6a1b9a'][k % 4], width: 1, points: { show: false } })));
      charts.push(new uPlot({ width: W, height: H, series: s, scales: { x: { time: false } }, legend: { show: false }, cursor: { show: false } },
        [[], ...Array.from({ length: n }, () => [])], box));
    } else {
      const cv = document.createElement('canvas');
      box.appendChild(cv);
      charts.push(new Chart(cv, { type: 'line', data: { datasets: Array.from({ length: n }, () => ({ data: [], borderWidth: 1, pointRadius: 0, parsing: false, normalized: true })) },
        options: { animation: false, responsive: true, maintainAspectRatio: false, events: [], scales: { x: { type: 'linear' } }, plugins: { legend: { display: false }, tooltip: { enabled: false } } } }));
    }
  }
  let last = 0, dirty = false, draws = 0;
  const ms = [];
  const ws = new WebSocket(origin.replace('http', 'ws') + '/ws');
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    for (const r of m.rows) {
      const a = r[1];
      put(rings[0][a], r[0], r[6] * 60 / (2 * Math.PI)); put(rings[1][a], r[0], r[2]);
      put(rings[2][a], r[0], r[4]); put(rings[3][a], r[0], r[8]);
      if (r[0] > last) last = r[0];
    }
    for (const c of m.cycles) { put(timing[0], c[0] * info.dt_s, c[1]); put(timing[1], c[0] * info.dt_s, c[3]); }
    dirty = true;
  };
  const draw = () => {
    if (dirty) {
      dirty = false;
      const s0 = performance.now(), t1 = last, t0 = Math.max(0, t1 - WIN);
      for (let c = 0; c < 5; c++) {
        const rs = c < 4 ? rings[c] : timing;
        const d = rs.map((r) => decimate(r, t0, t1));
        if (lib === 'uplot') {
          // uPlot wants one x array: each series on its own x, joined by index
          const xs = d[0][0];
          charts[c].setData([xs, ...d.map(([, ys]) => ys.slice(0, xs.length))]);
        } else {
          const ch = charts[c];
          d.forEach(([xs, ys], k) => { ch.data.datasets[k].data = xs.map((x, i) => ({ x, y: ys[i] })); });
          ch.options.scales.x.min = t0; ch.options.scales.x.max = t1;
          ch.update('none');
        }
      }
      draws++;
      ms.push(performance.now() - s0);
    }
    requestAnimationFrame(draw);
  };
  requestAnimationFrame(draw);
  await new Promise((r) => setTimeout(r, seconds * 1000));
  ms.sort((a, b) => a - b);
  return { draws, fps: draws / seconds, frame_ms_p50: ms[Math.floor(ms.length / 2)] || null };
}, { lib, seconds, origin: new URL(url).origin });
out.lib = lib;
out.chromium_cpu_pct = 100 * (chromiumCpu() - cpu0) / ((Date.now() - t0) / 1000);
console.log(JSON.stringify(out));
await browser.close();
