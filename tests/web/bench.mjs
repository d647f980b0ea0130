// The browser's CPU fallback against native mapit, on one machine in one
// run (#19 §1). A benchmark, not a test: it prints figures and asserts only
// that both sides computed the same thing.
//
//   node tests/web/bench.mjs --dist dist --mapit target/release/mapit \
//     --weights vitb.safetensors [--photos lund-03,lund-04,lund-05] [--threads 1,2] \
//     [--workers threads,relaxed,simd128] [--chromium /usr/bin/chromium]
//
// `--weights` is a full-size Mapper (ViT-B/14) file; scripts/bench-browser.sh
// generates one with random values (`--example random_weights`), so nothing
// is downloaded. The built app (`dist/`) is served here with its config's
// weights pointing at that file, in headless Chromium without WebGPU: the
// Mapper worker runs the CPU backend in wasm, once per build of the worker
// in `--workers` (`threads`: Chromium's choice on a cross-origin isolated
// page, relaxed SIMD with threads, once per thread count in `--threads`,
// `?threads=N`; `relaxed`: its choice on a page that is not isolated, one
// thread; `simd128`: the page made to see no relaxed SIMD, as in Safari,
// one thread; `threads-simd128`: that on an isolated page, per thread
// count). For each bundled
// sample photo the page predicts, the page's time (photo sent to the worker
// → prediction back) is read from `window.mapitState.predictMs`; then
// `mapit predict` runs on the very pixels and camera the page gave Mapper
// on as many threads (RAYON_NUM_THREADS), and its own "forward" figure is
// read from its output. The page and `mapit` must agree within 1e-4 on
// every probability. Printed: per photo the times and the load, then the
// medians and the ratios page / native at the same thread count, each
// photo's page time against the native run just after it.

import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

import { chromium } from 'playwright-core';

import { BASE_ARGS, bytesOf, headersFile, maxDiff, npyData, png, runScratch, serveDist, state, withoutRelaxedSimd } from './lib.mjs';

function args(argv) {
  const o = { chromium: '/usr/bin/chromium', photos: 'lund-03,lund-04,lund-05', threads: '1,2', workers: 'threads,relaxed,simd128' };
  for (let i = 2; i < argv.length; i++) o[argv[i].replace(/^--/, '')] = argv[++i];
  for (const k of ['dist', 'mapit', 'weights']) {
    if (!o[k]) throw new Error(`--${k} is required`);
  }
  return o;
}

const opts = args(process.argv);
const tmp = runScratch('web-bench');
const WEIGHTS_PATH = '/bench/weights.safetensors';

// dist/ as built, its config naming the benchmark's weights; with
// `isolated`, as a host that reads dist/_headers (COOP/COEP) serves it.
function serve(isolated) {
  const config = { ...JSON.parse(fs.readFileSync(path.join(opts.dist, 'config.json'))), weights: `.${WEIGHTS_PATH}` };
  return serveDist(opts.dist, {
    headers: isolated ? headersFile(opts.dist) : undefined,
    route: (p) => (p === '/config.json' ? { json: config } : p === WEIGHTS_PATH ? { file: opts.weights } : undefined),
  });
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
// Each run: a build of the worker at a thread count.
const threaded = (w) => w.startsWith('threads');
const runs = opts.workers.split(',').flatMap((w) => (threaded(w) ? threads.map((t) => ({ worker: w, t })) : [{ worker: w, t: 1 }]));
const isolated = await serve(true);
const plain = await serve(false);
let failed = false;
console.log(machine());

// The page's time per photo with one build of the worker on `t` threads,
// each followed by native mapit on the same input and thread count.
async function pageTimes({ worker, t }, rows) {
  const ctx = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(tmp, 'chromium-')), {
    executablePath: opts.chromium, headless: true,
    // No WebGL: the page's map (MapLibre on software WebGL here) would
    // draw on the page's thread, taking a core from the worker's threads.
    args: [...BASE_ARGS, '--disable-3d-apis', '--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1'],
  });
  ctx.setDefaultTimeout(1800000);
  const name = threaded(worker) ? `${worker} (${t})` : worker;
  const simd128 = worker.endsWith('simd128');
  try {
    const page = await ctx.newPage();
    page.on('pageerror', (e) => { failed = true; console.log(`page error: ${e.message}`); });
    if (simd128) await withoutRelaxedSimd(page);
    const url = threaded(worker) ? `${isolated.origin}/?threads=${t}` : `${plain.origin}/?isolate=0`;
    const times = [];
    for (const [n, id] of photos.entries()) {
      if (n === 0) await page.goto(`${url}#image=${id}`);
      else await page.evaluate((i) => { location.hash = `image=${i}`; }, id);
      await page.waitForFunction((i) => (window.mapitState?.predictedFor || '').startsWith(`${i}@`) && window.mapitState.prob,
        id, { timeout: 1800000, polling: 200 });
      if (n === 0) {
        const note = await page.locator('#backend').textContent();
        console.log(`${name} worker (Chromium ${ctx.browser()?.version() ?? ''}): "${note}"`);
        if ((await state(page, 'backend')) !== 'cpu' || simd128 === /relaxed SIMD/.test(note) || (await state(page, 'threads')) !== t) {
          throw new Error(`the page did not run the ${name} worker on the CPU`);
        }
      }
      times.push((await state(page, 'predictMs')) / 1000);
      // Where the page's time went: each stage from its start to the next.
      const stages = await state(page, 'stages');
      const end = (await state(page, 'predictStart')) + (await state(page, 'predictMs'));
      const split = (stages || []).map(([stage, at], i) => `${stage} ${(((stages[i + 1]?.[1] ?? end) - at) / 1000).toFixed(2)} s`).join(', ');
      const prob = await bytesOf(page, 'prob');
      // Native right after the page, on the same input: a change of load
      // on a shared machine then hits both sides of a ratio alike.
      const [w, h, fx, fy, cx, cy, roll, pitch] = await state(page, 'photoCamera');
      const input = { rgb: await bytesOf(page, 'photoRgb'), w, h, k: [fx, fy, cx, cy], roll, pitch };
      rows[n] ||= { id, size: `${w}×${h}`, native: {}, dp: 0, ratio: {}, memory: 0 };
      const r = native(input, t);
      (rows[n].native[t] ||= []).push(r.s);
      rows[n].ratio[name] = times[n] / r.s;
      rows[n].memory = Math.max(rows[n].memory, await state(page, 'memoryBytes'));
      const d = maxDiff(prob, r.prob);
      if (!(d <= 1e-4)) {
        failed = true;
        console.log(`${id}: the ${name} worker and mapit predict differ: max |Δp| = ${d}`);
      }
      rows[n].dp = Math.max(rows[n].dp, d);
      console.log(`  ${id} (${rows[n].size}): page ${times[n].toFixed(2)} s (${split}); native ${r.s.toFixed(2)} s on ${t}; load ${os.loadavg()[0].toFixed(2)}`);
    }
    return times;
  } finally {
    await ctx.close();
  }
}

const rows = [];
const pages = {};
try {
  for (const run of runs) pages[threaded(run.worker) ? `${run.worker} (${run.t})` : run.worker] = [await pageTimes(run, rows), run.t];
} finally {
  isolated.server.close();
  plain.server.close();
  // Its browser profiles and `mapit predict` outputs: ~360 MB a run.
  fs.rmSync(tmp, { recursive: true, force: true });
}
if (rows.length) {
  // The median over the photos: the page's first forward also pays for
  // growing the wasm memory and faulting its pages in.
  const ts = [...new Set(runs.map((r) => r.t))];
  const nat = Object.fromEntries(ts.map((t) => [t, median(rows.flatMap((r) => r.native[t] || []))]));
  console.log(`max |Δp| page / mapit predict: ${Math.max(...rows.map((r) => r.dp)).toExponential(1)}`);
  console.log(`the worker's wasm memory after a prediction (its peak): ${(Math.max(...rows.map((r) => r.memory)) / 2 ** 20).toFixed(0)} MiB`);
  console.log(`medians: ${ts.map((t) => `native on ${t} thread(s) ${nat[t].toFixed(2)} s`).join('; ')}`);
  for (const [name, [times, t]] of Object.entries(pages)) {
    const ratios = rows.map((r) => r.ratio[name]);
    console.log(`  ${name} worker on ${t} thread(s) ${median(times).toFixed(2)} s; ratio to native on ${t} (each photo against the native run after it): `
      + `median ${median(ratios).toFixed(2)}, min ${Math.min(...ratios).toFixed(2)}`);
  }
}
process.exit(failed ? 1 : 0);
