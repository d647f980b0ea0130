// The browser's CPU fallback against native mapit, on one machine in one
// run (#19 §1). A benchmark, not a test: it prints figures and asserts only
// that both sides computed the same thing.
//
//   node tests/web/bench.mjs --dist dist --mapit target/release/mapit \
//     --weights vitb.safetensors [--photos lund-03,lund-04,lund-05] [--threads 1,2] \
//     [--workers relaxed,simd128] [--chromium /usr/bin/chromium]
//
// `--weights` is a full-size Mapper (ViT-B/14) file; scripts/bench-browser.sh
// generates one with random values (`--example random_weights`), so nothing
// is downloaded. The built app (`dist/`) is served here with its config's
// weights pointing at that file, in headless Chromium without WebGPU: the
// Mapper worker runs the CPU backend in wasm, once per build of the worker
// in `--workers` (`relaxed`: Chromium's choice; `simd128`: the page made to
// see no relaxed SIMD, as in Safari). For each bundled sample photo
// the page predicts, the page's time (photo sent to the worker → prediction
// back) is read from `window.mapitState.predictMs`; then `mapit predict`
// runs on the very pixels and camera the page gave Mapper, once per thread
// count in `--threads` (RAYON_NUM_THREADS), and its own "forward" figure is
// read from its output. The page and `mapit` must agree within 1e-4 on
// every probability. Printed: per photo the times and the load, then the
// medians and the ratios page / native on one thread, each photo's page
// time against the native run just after it.

import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';

import { chromium } from 'playwright-core';

import { BASE_ARGS, TYPES, bytesOf, maxDiff, npyData, png, state, withoutRelaxedSimd } from './lib.mjs';

function args(argv) {
  const o = { chromium: '/usr/bin/chromium', photos: 'lund-03,lund-04,lund-05', threads: '1,2', workers: 'relaxed,simd128' };
  for (let i = 2; i < argv.length; i++) o[argv[i].replace(/^--/, '')] = argv[++i];
  for (const k of ['dist', 'mapit', 'weights']) {
    if (!o[k]) throw new Error(`--${k} is required`);
  }
  return o;
}

const opts = args(process.argv);
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mapit-web-bench-'));
const WEIGHTS_PATH = '/bench/weights.safetensors';

// dist/ as built, its config naming the benchmark's weights.
function serve() {
  const root = path.resolve(opts.dist);
  const config = { ...JSON.parse(fs.readFileSync(path.join(root, 'config.json'))), weights: `.${WEIGHTS_PATH}` };
  const server = http.createServer((req, res) => {
    let p = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    if (p === '/config.json') {
      res.writeHead(200, { 'content-type': 'application/json' });
      return res.end(JSON.stringify(config));
    }
    const file = p === WEIGHTS_PATH ? path.resolve(opts.weights) : path.join(root, path.normalize(p.endsWith('/') ? `${p}index.html` : p));
    if (file !== path.resolve(opts.weights) && !file.startsWith(root + path.sep)) {
      res.writeHead(404);
      return res.end();
    }
    fs.stat(file, (e, st) => {
      if (e || st.isDirectory()) {
        res.writeHead(404, { 'content-type': 'text/plain' });
        return res.end('Not Found');
      }
      res.writeHead(200, { 'content-type': TYPES[path.extname(file)] || 'application/octet-stream', 'content-length': st.size });
      fs.createReadStream(file).pipe(res);
    });
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () =>
    resolve({ server, origin: `http://127.0.0.1:${server.address().port}` })));
}

const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

// `mapit predict` on the page's input with `threads` threads: its forward
// time (s) and its probabilities.
function native(input, threads) {
  const dir = fs.mkdtempSync(path.join(tmp, 'predict-'));
  fs.writeFileSync(path.join(dir, 'photo.png'), png(input.rgb, input.w, input.h));
  const [fx, fy, cx, cy] = input.k;
  const r = spawnSync(opts.mapit, ['predict', '--backend', 'cpu', '--weights', opts.weights,
    '--image', path.join(dir, 'photo.png'), '--camera', `${fx},${fy},${cx},${cy}`, '--roll', String(input.roll),
    '--pitch', String(input.pitch), '--out', path.join(dir, 'out')],
  { env: { ...process.env, RAYON_NUM_THREADS: String(threads) }, encoding: 'utf8' });
  // Its figures go to stderr.
  const out = `${r.stderr}`;
  if (r.status !== 0) throw new Error(`mapit predict failed (${r.status}): ${out}`);
  const m = out.match(/forward ([\d.]+) s/);
  if (!m) throw new Error(`no forward time in mapit's output: ${out}`);
  return { s: Number(m[1]), prob: npyData(path.join(dir, 'out', 'photo_prob.npy')) };
}

function machine() {
  const info = fs.readFileSync('/proc/cpuinfo', 'utf8');
  const name = (info.match(/model name\s*:\s*(.*)/) || [])[1] || 'unknown CPU';
  const flags = ((info.match(/flags\s*:\s*(.*)/) || [])[1] || '').split(' ');
  const vec = ['avx512f', 'avx2', 'fma'].filter((f) => flags.includes(f)).join(' ');
  return `${name}; ${os.cpus().length} cores; ${vec}; load ${os.loadavg().map((l) => l.toFixed(2)).join(' ')}`;
}

const threads = opts.threads.split(',').map(Number);
const photos = opts.photos.split(',');
const workers = opts.workers.split(',');
const { server, origin } = await serve();
let failed = false;
console.log(machine());

// The page's time per photo with one build of the worker; the native
// times and the probabilities' agreement on the same inputs, once.
async function pageTimes(worker, rows) {
  const ctx = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(tmp, 'chromium-')), {
    executablePath: opts.chromium, headless: true,
    args: [...BASE_ARGS, '--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1'],
  });
  ctx.setDefaultTimeout(1800000);
  try {
    const page = await ctx.newPage();
    page.on('pageerror', (e) => { failed = true; console.log(`page error: ${e.message}`); });
    if (worker === 'simd128') await withoutRelaxedSimd(page);
    const times = [];
    for (const [n, id] of photos.entries()) {
      if (n === 0) await page.goto(`${origin}/#image=${id}`);
      else await page.evaluate((i) => { location.hash = `image=${i}`; }, id);
      await page.waitForFunction((i) => (window.mapitState?.predictedFor || '').startsWith(`${i}@`) && window.mapitState.prob,
        id, { timeout: 1800000, polling: 200 });
      if (n === 0) {
        const note = await page.locator('#backend').textContent();
        console.log(`${worker} worker (Chromium ${ctx.browser()?.version() ?? ''}): "${note}"`);
        if ((await state(page, 'backend')) !== 'cpu' || (worker === 'simd128') === /relaxed/.test(note)) {
          throw new Error(`the page did not run the ${worker} worker on the CPU`);
        }
      }
      times.push((await state(page, 'predictMs')) / 1000);
      const prob = await bytesOf(page, 'prob');
      // Native right after the page, on the same input: a change of load
      // on a shared machine then hits both sides of a ratio alike.
      const [w, h, fx, fy, cx, cy, roll, pitch] = await state(page, 'photoCamera');
      const input = { rgb: await bytesOf(page, 'photoRgb'), w, h, k: [fx, fy, cx, cy], roll, pitch };
      rows[n] ||= { id, size: `${w}×${h}`, native: {}, dp: 0, ratio: {} };
      for (const t of threads) {
        const r = native(input, t);
        (rows[n].native[t] ||= []).push(r.s);
        rows[n].prob = r.prob;
        if (t === threads[0]) rows[n].ratio[worker] = times[n] / r.s;
      }
      const d = maxDiff(prob, rows[n].prob);
      if (!(d <= 1e-4)) {
        failed = true;
        console.log(`${id}: the ${worker} worker and mapit predict differ: max |Δp| = ${d}`);
      }
      rows[n].dp = Math.max(rows[n].dp, d);
      console.log(`  ${id} (${rows[n].size}): page ${times[n].toFixed(2)} s; native ${threads.map((t) => `${rows[n].native[t].at(-1).toFixed(2)} s on ${t}`).join(', ')}; load ${os.loadavg()[0].toFixed(2)}`);
    }
    return times;
  } finally {
    await ctx.close();
  }
}

const rows = [];
const pages = {};
try {
  for (const w of workers) pages[w] = await pageTimes(w, rows);
} finally {
  server.close();
}
if (rows.length) {
  // The median over the photos: the page's first forward also pays for
  // growing the wasm memory and faulting its pages in.
  const nat = Object.fromEntries(threads.map((t) => [t, median(rows.flatMap((r) => r.native[t]))]));
  console.log(`max |Δp| page / mapit predict: ${Math.max(...rows.map((r) => r.dp)).toExponential(1)}`);
  console.log(`medians: ${threads.map((t) => `native on ${t} thread(s) ${nat[t].toFixed(2)} s`).join('; ')}`);
  for (const w of workers) {
    const ratios = rows.map((r) => r.ratio[w]);
    console.log(`  ${w} worker (1 thread) ${median(pages[w]).toFixed(2)} s; ratio to native on ${threads[0]} (each photo against the native run after it): `
      + `median ${median(ratios).toFixed(2)}, min ${Math.min(...ratios).toFixed(2)}`);
  }
}
process.exit(failed ? 1 : 0);
