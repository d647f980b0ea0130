// End-to-end test of the browser app in headless Chromium (Debian's, driven
// by playwright-core; nothing is downloaded).
//
//   node tests/web/e2e.mjs --dist dist --mapit target/debug/mapit \
//     --fixtures tests/fixtures --weights crates/mapper/tests/golden/weights.safetensors \
//     --checkpoint crates/mapper/tests/golden/weights_trained.ckpt \
//     [--legacy crates/mapper/tests/golden/weights_legacy.ckpt] [--out DIR] [--chromium /usr/bin/chromium]
//
// The built app (`dist/`) is served by a small static server here, with
// the COOP/COEP headers of dist/_headers (every step runs cross-origin
// isolated, as on a host that reads that file); the
// services it talks to — Mapillary's Graph API, tiles and image CDN,
// Overpass, Nominatim — are answered by `mapit fixtures serve` on another
// origin (so CORS is exercised as in production). The test model's weights
// stand in for Mapper's: as safetensors at a URL typed in (the shipped
// default, MIA's release on Hugging Face, is unreachable here), and as a
// trained checkpoint with Adam state at a Hugging Face-shaped path on the
// stand-in, read by ranges; and the same weights in the layout of MIA's
// released checkpoint (`--legacy`, by default beside `--checkpoint`: the
// old confidence head's three tensors and OmegaConf hyper_parameters).
//
// What is checked (each a numbered step in the output):
//  1. offline default: with every host but 127.0.0.1 unresolvable, the
//     bundled sample renders a mask that is identical, byte for byte, to
//     `mapit bev` for the same pose and style (both styles, two poses); a
//     sample photo gets a prediction through WebGPU; no request left
//     127.0.0.1 successfully and no page error occurred;
//  2. online: token → search → pick → the pair appears; the page's mask is
//     identical to `mapit bev` on the very OSM the page fetched (both
//     styles); a prediction appears through WebGPU with per-class IoU;
//     previous/next step along the sequence; the URL holds the image and
//     reopening it shows the same photo;
//  2d. own photo: a JPEG written by Pillow with EXIF Orientation 6, GPS,
//     direction and focal is shown upright at its EXIF pose with the OSM
//     mask (identical to `mapit bev`), a prediction and IoU; the URL holds
//     the pose and field of view, not the photo, and reopens the pose; a
//     JPEG without EXIF is placed by a click, turned by a drag from the
//     camera, and its field of view set by the slider (Mapper runs again);
//  3. WebGPU unavailable (Chromium without --enable-unsafe-webgpu): the CPU
//     fallback predicts the same pair, says so, and agrees with WebGPU
//     (max |Δp| ≤ 1e-4); both run in the Mapper worker, so during a CPU
//     prediction the page has no long task over 200 ms; the threaded
//     relaxed-SIMD worker runs here on navigator.hardwareConcurrency
//     threads, and where WebAssembly rejects relaxed SIMD the threaded
//     SIMD128 worker gives the same probabilities as `mapit predict`;
//     from a host without headers the single-thread relaxed-SIMD and
//     SIMD128 workers do too and the note says why, and with the app's service worker
//     (isolate.js) the page reloads isolated and gets its threads; a pool
//     thread that traps is reported by the page, which stops the worker
//     instead of waiting for ever;
//     Cancel stops a prediction and Mapper restarts in a new worker;
//  4. errors: a malformed token, a revoked token, a rate limit, no images
//     nearby, Overpass busy, a place not found, weights missing — each shows
//     its message and the app still works afterwards;
//  5. budgets: wasm + JS gzipped, the page and its largest worker build
//     (≤ 3 MB; four worker builds), and the page's own render times
//     (reported; the 50 ms budget is printed, not asserted).
// Screenshots (laptop and phone layouts) go to --out.

import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';

import { BASE_ARGS, bytesOf, headersFile, maxDiff, npyData, png, runScratch, serveDist, state, withoutRelaxedSimd } from './lib.mjs';
import { chromium } from 'playwright-core';

const WEBGPU = '--enable-unsafe-webgpu';
const TOKEN = 'MLY|4242424242|e2e0000000000000000000000000000';

function args(argv) {
  const o = { chromium: '/usr/bin/chromium', out: 'out/web-e2e' };
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i].replace(/^--/, '');
    o[k] = argv[++i];
  }
  for (const k of ['dist', 'mapit', 'fixtures', 'weights', 'checkpoint']) {
    if (!o[k]) throw new Error(`missing --${k} (see the header of ${argv[1]})`);
  }
  o.legacy ||= path.join(path.dirname(o.checkpoint), 'weights_legacy.ckpt');
  return o;
}

const opts = args(process.argv);
fs.mkdirSync(opts.out, { recursive: true });
const tmp = runScratch('web-e2e');
let failures = 0;
let step = '';
const log = (...a) => console.log(...a);
function check(ok, what) {
  if (ok) log(`  ok   ${what}`);
  else { failures++; log(`  FAIL ${what}`); }
  return ok;
}

// ------------------------------------------------------------- stand-in

// MIA's release lives at a Hugging Face path; the stand-in serves the
// golden trained checkpoint (weights + Adam state) at the same shape of path.
const HF_FILE = 'mapitanywhere/mapper/resolve/main/weights/mapper-excl-ood/model.ckpt';
const HF_LEGACY = 'mapitanywhere/mapper/resolve/main/weights/mapper-excl-ood/legacy.ckpt';

function startStandIn() {
  const hf = path.join(tmp, 'hf');
  fs.mkdirSync(path.join(hf, 'mapitanywhere/mapper/weights/mapper-excl-ood'), { recursive: true });
  fs.copyFileSync(opts.checkpoint, path.join(hf, 'mapitanywhere/mapper/weights/mapper-excl-ood/model.ckpt'));
  fs.copyFileSync(opts.legacy, path.join(hf, 'mapitanywhere/mapper/weights/mapper-excl-ood/legacy.ckpt'));
  return new Promise((resolve, reject) => {
    const p = spawn(opts.mapit, ['fixtures', 'serve', '--dir', opts.fixtures, '--port', '0', '--weights', hf],
      { stdio: ['ignore', 'pipe', 'inherit'] });
    let buf = '';
    p.stdout.on('data', (d) => {
      buf += d;
      const m = buf.match(/ on (http:\/\/127\.0\.0\.1:\d+)/);
      if (m) resolve({ proc: p, base: m[1] });
    });
    p.on('exit', (c) => reject(new Error(`mapit fixtures serve exited with ${c}`)));
  });
}

async function fault(base, service, kind, times = 1) {
  const r = await fetch(`${base}/_control/fault?service=${service}&kind=${kind}&times=${times}`, { method: 'POST' });
  if (!r.ok) throw new Error(`fault injection failed: ${r.status}`);
}

// Stand-in controls: `mode?tile_auth=query`, `mode?ranges=off`, `reset`.
async function control(base, what) {
  const r = await fetch(`${base}/_control/${what}`, { method: 'POST' });
  if (!r.ok) throw new Error(`stand-in control ${what} failed: ${r.status}`);
}
const sentBytes = async (base) => (await (await fetch(`${base}/_control/bytes`)).json());

// ---------------------------------------------------------- static server

// dist/ as a host that reads dist/_headers serves it (COOP/COEP: the page
// is cross-origin isolated), or, with `state.plainHost`, as one that sends
// no headers of its own (GitHub Pages: the app's service worker adds them).
function startStatic(state) {
  const headers = headersFile(opts.dist);
  return serveDist(opts.dist, {
    headers: (p) => (state.plainHost ? {} : headers(p)),
    route: (p) => (p === '/config.json' && state.config ? { json: state.config }
      : p === '/weights/mapper.safetensors' && state.weights ? { file: opts.weights }
        : p === '/mapit-thread.js' && state.threadFault ? { file: state.threadFault }
          : p === '/real-thread.js' ? { file: path.join(opts.dist, 'mapit-thread.js') } : undefined),
  });
}

// -------------------------------------------------------------- browser

async function launch(extra) {
  const dir = fs.mkdtempSync(path.join(tmp, 'chromium-'));
  const ctx = await chromium.launchPersistentContext(dir, {
    executablePath: opts.chromium, headless: true, args: [...BASE_ARGS, ...extra],
    viewport: { width: 1280, height: 860 },
  });
  // On a busy machine loading the app (wasm, MapLibre) can take far longer
  // than Playwright's 30 s default; every step waits on a condition, so a
  // generous ceiling costs nothing when things are fast.
  ctx.setDefaultNavigationTimeout(180000);
  ctx.setDefaultTimeout(180000);
  return ctx;
}

function watch(page) {
  const w = { errors: [], requests: [] };
  page.on('pageerror', (e) => w.errors.push(`uncaught: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error' && /Content Security Policy|panicked|RuntimeError/.test(m.text())) w.errors.push(m.text());
  });
  page.on('request', (r) => w.requests.push(r.url()));
  return w;
}

async function waitFor(page, fn, arg, what, timeout = 120000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 100 });
    return true;
  } catch (e) {
    const err = await page.evaluate(() => [...document.querySelectorAll('.error')].map((e) => e.textContent).join(' | '));
    log(`  (waiting for ${what} failed: ${e.message.split('\n')[0]}; page errors: ${err || 'none'})`);
    return false;
  }
}
// Until the page has predicted photo `id` (the CPU fallback's time).
const predicted = (page, id, what) => waitFor(page, (i) => (window.mapitState?.predictedFor || '').startsWith(`${i}@`), id, what, 300000);
const errorText = (page) => page.evaluate(() => [...document.querySelectorAll('.error')].map((e) => e.textContent).join(' | '));

// ------------------------------------------------------------ mapit bev

let cliRuns = 0;
function cliMask(osmBytesOrPath, poseStr, style) {
  const dir = path.join(tmp, `bev-${cliRuns++}`);
  fs.mkdirSync(dir, { recursive: true });
  let osm = osmBytesOrPath;
  if (Buffer.isBuffer(osmBytesOrPath)) {
    const head = osmBytesOrPath.subarray(0, 64).toString();
    osm = path.join(dir, head.includes('<') ? 'area.osm' : 'area.pbf');
    fs.writeFileSync(osm, osmBytesOrPath);
  }
  const [lat, lon, heading] = poseStr.split(',');
  fs.writeFileSync(path.join(dir, 'poses.json'), `[{"id":"web","lat":${lat},"lon":${lon},"heading":${heading}}]`);
  execFileSync(opts.mapit, ['-q', 'bev', '--osm', osm, '--poses', path.join(dir, 'poses.json'),
    '--out', path.join(dir, 'out'), '--style', style], { stdio: ['ignore', 'ignore', 'inherit'] });
  return npyData(path.join(dir, 'out', 'semantic_masks', 'web.npy'));
}

async function maskMatchesCli(page, osm, what) {
  const mask = await bytesOf(page, 'mask');
  const pose = await state(page, 'maskPose');
  const style = await state(page, 'maskStyle');
  if (!mask) return check(false, `${what}: the page exposes its mask`);
  const cli = cliMask(osm, pose, style);
  let diff = 0;
  for (let i = 0; i < cli.length; i++) if ((cli[i] !== 0) !== (mask[i] !== 0)) diff++;
  const set = cli.reduce((a, v) => a + (v !== 0), 0);
  return check(cli.length === mask.length && diff === 0 && set > 0,
    `${what}: mask identical to \`mapit bev --style ${style}\` at ${pose} (${set} set values, ${diff} differ)`);
}

// The page's last prediction against `mapit predict` on the very pixels,
// camera and gravity the page gave Mapper, with the same weights file.
async function predictionMatchesCli(page, weights, what) {
  const rgb = await bytesOf(page, 'photoRgb');
  const [w, h, fx, fy, cx, cy, roll, pitch] = await state(page, 'photoCamera');
  const prob = await bytesOf(page, 'prob');
  const dir = path.join(tmp, `predict-${cliRuns++}`);
  fs.mkdirSync(dir, { recursive: true });
  fs.writeFileSync(path.join(dir, 'photo.png'), png(rgb, w, h));
  execFileSync(opts.mapit, ['-q', 'predict', '--weights', weights, '--image', path.join(dir, 'photo.png'),
    '--camera', `${fx},${fy},${cx},${cy}`, '--roll', String(roll), '--pitch', String(pitch), '--out', path.join(dir, 'out')],
  { stdio: ['ignore', 'ignore', 'inherit'] });
  const cli = npyData(path.join(dir, 'out', 'photo_prob.npy'));
  const d = maxDiff(prob, Buffer.from(cli));
  return check(prob.length === cli.length && d <= 1e-4,
    `${what}: the prediction equals \`mapit predict\` on the same pixels and camera (max |Δp| = ${d.toExponential(2)})`);
}

async function setStyle(page, style) {
  const seq = await state(page, 'seq');
  await page.selectOption('.controls select', style);
  await waitFor(page, ([s, n]) => window.mapitState.maskStyle === s && window.mapitState.seq > n, [style, seq], `style ${style}`);
}

async function clickMapCentre(page) {
  const box = await page.locator('#map canvas.maplibregl-canvas').boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
}

// ---------------------------------------------------------------- steps

async function offline(origin, shared) {
  log('1. offline default (no token; every host but 127.0.0.1 unresolvable)');
  shared.config = null; // the shipped config.json: the real services
  shared.weights = true;
  const ctx = await launch([WEBGPU, '--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1']);
  const page = await ctx.newPage();
  const w = watch(page);
  await page.goto(`${origin}/`);
  check(await waitFor(page, () => window.mapitState && window.mapitState.maskSource === 'sample', null, 'the first mask'),
    'the sample mask appears');
  const sample = path.resolve(opts.dist, 'sample/helsinki.osm.pbf');
  await maskMatchesCli(page, sample, 'start pose, mapit');
  await setStyle(page, 'mia-2024');
  await maskMatchesCli(page, sample, 'start pose, mia-2024');
  // A click elsewhere on the sample: the map centre after a hash jump.
  await page.goto(`${origin}/#map=17/60.171000/24.941500`);
  await waitFor(page, () => window.mapitState && window.mapitState.maskSource === 'sample', null, 'mask after reload');
  const before = await state(page, 'maskPose');
  await clickMapCentre(page);
  await waitFor(page, (b) => window.mapitState.maskPose !== b, before, 'a mask for the clicked point');
  const clicked = await state(page, 'maskPose');
  check(clicked !== before && Math.abs(+clicked.split(',')[0] - 60.171) < 0.001, `a click renders the clicked point (${clicked})`);
  await maskMatchesCli(page, sample, 'clicked point');
  // Heading slider: render times.
  const times = [];
  for (let h = 0; h < 360; h += 15) {
    const seq = await state(page, 'seq');
    await page.locator('#heading').fill(String(h));
    await waitFor(page, (n) => window.mapitState.seq > n, seq, 'heading render');
    times.push(await state(page, 'renderMs'));
  }
  times.sort((a, b) => a - b);
  shared.renderMs = times;
  log(`  info render time per mask over 24 headings: median ${times[12].toFixed(1)} ms, max ${times[23].toFixed(1)} ms (budget 50 ms)`);
  await page.screenshot({ path: path.join(opts.out, 'offline-mask.png') });
  // The default weights are MIA's release on Hugging Face, unreachable
  // offline: the page says which URL failed; a URL typed in loads instead.
  check(await waitFor(page, () => /huggingface\.co\/mapitanywhere\/mapper/.test(document.querySelector('#weights-error')?.textContent || ''),
    null, 'the default weights fail offline'), `offline, the default weights (MIA's release) fail naming the URL: "${await errorText(page)}"`);
  await page.locator('.model form input').fill(`${origin}/weights/mapper.safetensors`);
  await page.locator('.model form button').click();
  check(await waitFor(page, () => !!document.querySelector('#weights-ready'), null, 'weights'), 'weights from a URL typed in load');
  await page.goto(`${origin}/#image=lund-03`);
  check(await waitFor(page, () => window.mapitState && window.mapitState.photoId === 'lund-03' && window.mapitState.prob, null, 'sample prediction'),
    'a sample photo gets a prediction');
  shared.sampleProb = await bytesOf(page, 'prob');
  check((await state(page, 'backend')) === 'webgpu', `…through WebGPU (${await page.locator('#backend').textContent()})`);
  check((await page.locator('#mask-note').textContent()).includes('No OSM'), 'the sample photo says it has no mask to compare with');
  await page.locator('#next').click();
  check(await waitFor(page, () => window.mapitState.photoId === 'lund-04', null, 'next sample photo'), 'Next steps to lund-04');
  await page.screenshot({ path: path.join(opts.out, 'offline-photo.png') });
  const outside = w.requests.filter((u) => !u.startsWith(origin) && !u.startsWith('blob:') && !u.startsWith('data:'));
  log(`  info requests off 127.0.0.1 (all unresolvable): ${[...new Set(outside.map((u) => new URL(u).host))].join(', ') || 'none'}`);
  check(w.errors.length === 0, `no page errors (${w.errors.slice(0, 3).join(' / ')})`);
  await ctx.close();
}

function firstImage() {
  const dir = path.join(opts.fixtures, 'mapillary/graph');
  const e = fs.readdirSync(dir).filter((f) => f.endsWith('.json')).sort()
    .map((f) => JSON.parse(fs.readFileSync(path.join(dir, f)))).find((v) => v.computed_geometry);
  return { id: e.id, lon: e.computed_geometry.coordinates[0], lat: e.computed_geometry.coordinates[1], seq: e.sequence };
}

async function useToken(page, token) {
  await page.locator('.token input[type=password]').fill(token);
  await page.locator('.token button[type=submit]').click();
}

async function pickAt(page, img) {
  await page.evaluate(({ lat, lon }) => { location.hash = `map=19/${lat}/${lon}`; }, img);
  await page.reload({ waitUntil: 'domcontentloaded' });
  await page.locator('#map canvas.maplibregl-canvas').waitFor();
  // The app has booted (its state is published) and the map has drawn its
  // first frame at the address' position: a click now lands where meant.
  await waitFor(page, () => window.mapitState && document.querySelector('#map')?.dataset.mapReady === '1',
    null, 'app booted and map drawn');
  const seq = await state(page, 'seq');
  await clickMapCentre(page);
  return seq;
}

async function online(origin, shared, standin) {
  log('2. online: token, search, pick, pair, prediction, sequence, URL');
  shared.config = {
    osm_tiles: '', mapillary_tiles: `${standin}/tiles`, mapillary_graph: `${standin}/graph`,
    overpass: `${standin}/overpass`, nominatim: `${standin}/nominatim`, weights: 'weights/mapper.safetensors',
    // A busy Overpass is asked again after 1 s, twice (the shipped default
    // waits 30, 60 and 120 s, as its operators ask).
    overpass_retry_s: [1, 1],
  };
  shared.weights = true;
  const ctx = await launch([WEBGPU]);
  const page = await ctx.newPage();
  const w = watch(page);
  const tiles = [];
  page.on('request', (r) => {
    if (r.url().includes('/mly1_public/')) tiles.push({ url: r.url(), auth: r.headers().authorization || '' });
  });
  await page.goto(`${origin}/`);
  await waitFor(page, () => window.mapitState && window.mapitState.maskSource === 'sample', null, 'start');
  await useToken(page, TOKEN);
  check(await page.locator('.forget').isVisible(), 'the token is accepted and "Forget token" shows');
  check((await page.evaluate(() => localStorage.getItem('mapit.mapillary-token'))) === TOKEN, 'the token is kept in localStorage');
  await page.locator('.search input').fill('Grand Junction');
  await page.locator('.search button').click();
  check(await waitFor(page, () => window.mapitState.place, null, 'search'), `search flies to ${await state(page, 'place')}`);
  const img = firstImage();
  await pickAt(page, img);
  check(await waitFor(page, () => window.mapitState.photoId && window.mapitState.maskSource === 'overpass', null, 'the pair'),
    `the pair appears (image ${await state(page, 'photoId')})`);
  // The recorded images have no camera `model`: MIA's pipeline drops them,
  // and the page says which filter does.
  const verdict = await state(page, 'curateVerdict');
  check(/camera_model_filter/.test(verdict || '') && /model is missing/.test(await page.locator('#curate-verdict').textContent()),
    `the page says mapit curate would reject this image: "${await page.locator('#curate-verdict').textContent()}"`);
  // MapLibre asks for the coverage tiles in its own time (later on a busy
  // machine): wait for the first before judging them.
  const t0 = Date.now();
  while (tiles.length === 0 && Date.now() - t0 < 120000) await new Promise((r) => setTimeout(r, 100));
  check(tiles.length > 0 && tiles.every((t) => t.auth === `OAuth ${TOKEN}` && !t.url.includes('access_token')),
    `the coverage layer loads ${tiles.length} mly1_public tiles, the token only in their Authorization header`);
  check(w.requests.every((u) => !u.includes(TOKEN) && !u.includes(encodeURIComponent(TOKEN))), 'no request URL carries the token');
  const osm = await bytesOf(page, 'osm');
  await setStyle(page, 'mapit');
  await maskMatchesCli(page, osm, 'Mapillary pair, mapit');
  check(await waitFor(page, () => window.mapitState.prob && window.mapitState.iou, null, 'prediction'), 'a prediction appears, with IoU');
  check((await state(page, 'backend')) === 'webgpu', `…through WebGPU (${await page.locator('#backend').textContent()})`);
  // The weights sit on the GPU as f16 only where the adapter has
  // shader-f16 (SwiftShader has not), and the page says which.
  const adapterF16 = await page.evaluate(async () => !!(await navigator.gpu.requestAdapter())?.features.has('shader-f16'));
  const storage = await state(page, 'weightStorage');
  const note = await page.locator('#backend').textContent();
  check(adapterF16 ? storage === 'f16' || storage === 'mixed' : storage === 'f32' && /no shader-f16/.test(note),
    `the weights on the GPU follow the adapter (shader-f16: ${adapterF16}): ${storage}, "${note}"`);
  const iou = await state(page, 'iou');
  check(iou.length === 6 && iou.every((v) => v >= 0 && v <= 1), `per-class IoU shown: ${iou.map((v) => v.toFixed(3)).join(' ')}`);
  shared.gpuProb = await bytesOf(page, 'prob');
  shared.pairId = await state(page, 'photoId');
  await page.screenshot({ path: path.join(opts.out, 'online-pair-laptop.png') });
  await setStyle(page, 'mia-2024');
  await maskMatchesCli(page, osm, 'Mapillary pair, mia-2024');
  const hash = await page.evaluate(() => location.hash);
  check(hash.includes(`image=${shared.pairId}`), `the URL holds the image (${hash})`);
  // Sequence stepping.
  const first = shared.pairId;
  const next = page.locator('#next');
  const prev = page.locator('#prev');
  const canNext = !(await next.isDisabled());
  await (canNext ? next : prev).click();
  check(await waitFor(page, (f) => window.mapitState.photoId !== f && window.mapitState.maskSource === 'overpass', first, 'step'),
    `${canNext ? 'Next' : 'Previous'} steps along the sequence to ${await state(page, 'photoId')}`);
  // Reopening the shared URL shows the first photo again.
  const page2 = await ctx.newPage();
  await page2.setViewportSize({ width: 390, height: 844 });
  await page2.goto(`${origin}/${hash}`);
  check(await waitFor(page2, (f) => window.mapitState && window.mapitState.photoId === f, first, 'shared URL'), 'a shared URL reopens the same photo');
  await page2.screenshot({ path: path.join(opts.out, 'online-pair-phone.png'), fullPage: true });
  await page.locator('.forget').click();
  check((await page.evaluate(() => localStorage.getItem('mapit.mapillary-token'))) === null, '"Forget token" removes it');
  check(w.errors.length === 0, `no page errors (${w.errors.slice(0, 3).join(' / ')})`);
  await ctx.close();
}

// What the page reads beyond the checkpoint's directory, data.pkl and
// storages: the first request learns the file's length with a one-byte
// range at offset 0 (a CORS-safelisted range; docs/app.md).
const PROBE_BYTES = 1;

async function rangedWeights(origin, shared, standin) {
  log('2b. MIA-style checkpoint (weights + Adam state) by HTTP ranges from a Hugging Face-shaped URL');
  const b = JSON.parse(fs.readFileSync(opts.checkpoint.replace(/\.ckpt$/, '.json')));
  const needed = b.file_bytes - b.central_directory_offset + b.data_pkl_bytes + b.state_dict_storage_bytes;
  const url = `${standin}/hf/${HF_FILE}`;
  shared.config = { ...shared.config, weights: url };
  const ctx = await launch([WEBGPU]);
  const page = await ctx.newPage();
  const w = watch(page);
  const predict = async (what) => {
    await page.goto(`${origin}/#image=lund-03`);
    await page.reload();
    const ok = await waitFor(page, () => window.mapitState && window.mapitState.photoId === 'lund-03' && window.mapitState.prob
      && document.querySelector('#weights-ready'), null, what);
    return ok ? bytesOf(page, 'prob') : null;
  };
  await control(standin, 'reset');
  let prob = await predict('ranged weights');
  let sent = (await sentBytes(standin)).weights || 0;
  check(prob && sent <= needed * 1.01 && sent < b.file_bytes / 2,
    `the checkpoint is read by ranges: ${sent} B of a ${b.file_bytes} B file (state_dict ${b.state_dict_storage_bytes} B, needed ${needed} B)`);
  check(prob && shared.sampleProb && maxDiff(prob, shared.sampleProb) <= 1e-6,
    `…and predicts what the same weights as safetensors predict (max |Δp| ${prob && shared.sampleProb ? maxDiff(prob, shared.sampleProb) : '?'})`);
  // MIA's released layout: the legacy head's storages are not fetched, the
  // prediction is the same, and the note warns of nothing.
  const plainProb = prob;
  const lb = JSON.parse(fs.readFileSync(opts.legacy.replace(/\.ckpt$/, '.json')));
  shared.config = { ...shared.config, weights: `${standin}/hf/${HF_LEGACY}` };
  await control(standin, 'reset');
  prob = await predict('legacy checkpoint');
  sent = (await sentBytes(standin)).weights || 0;
  check(prob && sent === lb.ranged_bytes + PROBE_BYTES,
    `the released layout is read by ranges without the legacy head: ${sent} B (${lb.ranged_bytes} B needed, the head's storages ${lb.legacy_entry_bytes} B)`);
  check(prob && plainProb && maxDiff(prob, plainProb) === 0,
    `…and predicts exactly what the checkpoint without the legacy head predicts (max |Δp| ${prob && plainProb ? maxDiff(prob, plainProb) : '?'})`);
  const legacyNote = await page.locator('#backend').textContent().catch(() => '');
  check(prob && !/warning/i.test(legacyNote), `…with no warning in the model note: "${legacyNote}"`);
  shared.config = { ...shared.config, weights: url };
  // The second visit downloads nothing: the converted weights are cached.
  await control(standin, 'reset');
  prob = await predict('cached weights');
  sent = (await sentBytes(standin)).weights || 0;
  const ready = await page.locator('#weights-ready').textContent().catch(() => '');
  check(prob && sent === 0 && /browser cache/.test(ready), `a second visit loads the weights from the cache (${sent} B downloaded): "${ready}"`);
  await hubRedirect(page, standin, predict, { plainProb, needed, lb });
  // A server without range support: the whole file, the same prediction.
  await page.evaluate(() => caches.keys().then((ks) => Promise.all(ks.map((k) => caches.delete(k)))));
  await control(standin, 'mode?ranges=off');
  await control(standin, 'reset');
  prob = await predict('whole-file weights');
  sent = (await sentBytes(standin)).weights || 0;
  check(prob && sent === b.file_bytes && maxDiff(prob, shared.sampleProb) <= 1e-6,
    `without range support the whole file (${sent} B) gives the same prediction`);
  await control(standin, 'mode?ranges=on');
  // A wrong path: the page names the URL and says how to set another.
  shared.config = { ...shared.config, weights: url.replace('model.ckpt', 'nope.ckpt') };
  await page.reload();
  check(await waitFor(page, () => /No Mapper weights at .*nope\.ckpt.*Settings/.test(document.querySelector('#weights-error')?.textContent || ''),
    null, '404'), `a missing checkpoint: "${await errorText(page)}"`);
  // The visitor can cancel a download: with slow answers, Cancel stops it,
  // the page says so, and no further range is asked for.
  shared.config = { ...shared.config, weights: url };
  await page.evaluate(() => caches.keys().then((ks) => Promise.all(ks.map((k) => caches.delete(k)))));
  await control(standin, 'reset');
  await fault(standin, 'weights', 'slow:3000', 8);
  await page.reload();
  await page.locator('#weights-cancel').click();
  const cancelled = await waitFor(page, () => /cancelled/.test(document.querySelector('#weights-error')?.textContent || ''), null, 'cancel');
  const asked = (await (await fetch(`${standin}/_control/counts`)).json()).weights || 0;
  check(cancelled && asked <= 2 && !(await page.locator('#weights-ready').count()),
    `Cancel stops the download (${asked} request(s) made): "${await errorText(page)}"`);
  await control(standin, 'reset');
  shared.config = { ...shared.config, weights: 'weights/mapper.safetensors' };
  check(w.errors.length === 0, `no page errors (${w.errors.slice(0, 3).join(' / ')})`);
  await ctx.close();
}

// Hugging Face as it answers: `resolve/` is a 302 to a signed URL on a CDN
// of another origin (the stand-in's second port), which serves ranges with
// CORS on GET; in the strict mode it refuses preflights, so only
// CORS-simple requests reach the file. The weights load by ranges in both
// modes; the cached weights keep the ETag they were read under, stand
// while the file is unchanged, and a changed file is fetched again.
async function hubRedirect(page, standin, predict, { plainProb, needed, lb }) {
  const clearCache = () => page.evaluate(() => caches.keys().then((ks) => Promise.all(ks.map((k) => caches.delete(k)))));
  const file = path.join(tmp, 'hf', 'mapitanywhere/mapper/weights/mapper-excl-ood/model.ckpt');
  const url = `${standin}/hf/${HF_FILE}`;
  for (const mode of ['redirect', 'strict']) {
    await clearCache();
    await control(standin, `mode?hf=${mode}`);
    await control(standin, 'reset');
    const prob = await predict(`weights through the Hub's redirect (${mode})`);
    const sent = (await sentBytes(standin)).weights || 0;
    check(prob && sent <= needed * 1.01 + PROBE_BYTES && maxDiff(prob, plainProb) === 0,
      `${mode}: through a 302 to another origin, by ranges (${sent} B, ${needed} B needed), the same prediction`);
  }
  // The strict CDN does refuse what a browser preflights (a suffix range).
  const suffix = await page.evaluate((u) => fetch(u, { headers: { Range: 'bytes=-8192' } }).then((r) => `HTTP ${r.status}`, () => 'refused'), url);
  check(suffix === 'refused', `the strict CDN refuses a preflighted suffix range (${suffix})`);
  await control(standin, 'reset');
  let prob = await predict('cached, unchanged');
  let sent = (await sentBytes(standin)).weights || 0;
  let ready = await page.locator('#weights-ready').textContent().catch(() => '');
  check(prob && sent === 0 && /browser cache/.test(ready), `unchanged on the server, the cached weights stand (${sent} B downloaded): "${ready}"`);
  // Other bytes (the released layout), the same weights: a new ETag.
  fs.copyFileSync(opts.legacy, file);
  await control(standin, 'reset');
  prob = await predict('changed file');
  sent = (await sentBytes(standin)).weights || 0;
  ready = await page.locator('#weights-ready').textContent().catch(() => '');
  check(prob && sent === lb.ranged_bytes + PROBE_BYTES && !/browser cache/.test(ready) && maxDiff(prob, plainProb) === 0,
    `a changed file is fetched again, not taken from the cache (${sent} B): "${ready}"`);
  fs.copyFileSync(opts.checkpoint, file);
  await clearCache();
  await control(standin, 'mode?hf=direct');
  await control(standin, 'reset');
}

async function tileToken(origin, shared, standin) {
  log('2c. coverage tiles that take the token only as ?access_token=, or only as the header');
  const ctx = await launch([WEBGPU]);
  const page = await ctx.newPage();
  const w = watch(page);
  const tiles = [];
  page.on('response', (r) => {
    if (r.url().includes('/mly1_public/')) tiles.push({ url: r.url(), auth: r.request().headers().authorization || '', status: r.status() });
  });
  await page.goto(`${origin}/`);
  await waitFor(page, () => window.mapitState && window.mapitState.maskSource === 'sample', null, 'start');
  await useToken(page, TOKEN);
  const img = firstImage();
  const enc = encodeURIComponent(TOKEN);
  for (const mode of ['query', 'header']) {
    await control(standin, `mode?tile_auth=${mode}`);
    tiles.length = 0;
    await pickAt(page, img);
    await waitFor(page, () => window.mapitState.photoId && window.mapitState.maskSource === 'overpass', null, `pair (${mode})`);
    const t0 = Date.now();
    while (!tiles.some((t) => t.status === 200) && Date.now() - t0 < 60000) await new Promise((r) => setTimeout(r, 100));
    const ok = tiles.filter((t) => t.status === 200);
    if (mode === 'query') {
      const refused = tiles.filter((t) => t.status === 401);
      check(ok.length > 0 && ok.every((t) => t.url.includes('access_token=') && t.auth === '')
        && refused.length >= 1 && refused.every((t) => !t.url.includes('access_token') && t.auth === `OAuth ${TOKEN}`),
      `query-only tiles: ${refused.length} refused with the header, then ${ok.length} loaded with ?access_token=`);
    } else {
      check(ok.length > 0 && tiles.every((t) => t.status === 200 && t.auth === `OAuth ${TOKEN}` && !t.url.includes('access_token')),
        `header-only tiles: ${ok.length} loaded with the header, none with the token in the URL`);
    }
    // The token in a tile URL goes nowhere else: not to another service,
    // not into the page, the address, storage or the Cache API.
    const leaks = await page.evaluate(async ([tok, e]) => {
      const has = (v) => typeof v === 'string' && (v.includes(tok) || v.includes(e));
      const stored = Object.keys(localStorage).filter((k) => k !== 'mapit.mapillary-token').some((k) => has(localStorage.getItem(k)));
      let cached = false;
      for (const k of await caches.keys()) for (const r of await (await caches.open(k)).keys()) cached = cached || has(r.url);
      return { page: has(document.documentElement.outerHTML), address: has(location.href), stored, cached };
    }, [TOKEN, enc]);
    check(Object.values(leaks).every((v) => !v), `${mode}: the token is in no page text, address, storage or cache (${JSON.stringify(leaks)})`);
    check(w.requests.filter((u) => u.includes(enc) || u.includes(TOKEN)).every((u) => u.includes('/mly1_public/')),
      `${mode}: only coverage tile URLs ever carry the token`);
  }
  await control(standin, 'mode?tile_auth=either');
  check(w.errors.length === 0, `no page errors (${w.errors.slice(0, 3).join(' / ')})`);
  await ctx.close();
}

// A JPEG as a phone writes it, made by Pillow (crates/photo/tests/pillow_exif.py)
// from a real Lund photo: EXIF Orientation (pixels stored turned), GPS,
// GPSImgDirection and focal length as `spec` says.
function phoneJpeg(name, spec) {
  const out = path.join(tmp, name);
  execFileSync('python3', [path.resolve('crates/photo/tests/pillow_exif.py'), 'write',
    path.join(opts.fixtures, 'images/lund/05.jpg'), out, JSON.stringify(spec)], { stdio: 'inherit' });
  return out;
}
const dms = (x) => {
  const a = Math.abs(x);
  const d = Math.floor(a);
  const m = Math.floor((a - d) * 60);
  return [d, m, Math.round(((a - d) * 60 - m) * 60 * 10000) / 10000];
};
const headingOf = (pose) => +pose.split(',')[2];
const angleDist = (a, b) => Math.abs(((a - b + 540) % 360) - 180);

async function ownPhoto(origin, shared) {
  log('2d. the visitor\'s own photo (EXIF GPS, direction, orientation, focal; or placed and turned on the map)');
  const img = firstImage();
  const withExif = phoneJpeg('phone-exif.jpg', {
    orientation: 6, lat_ref: img.lat < 0 ? 'S' : 'N', lat: dms(img.lat), lon_ref: img.lon < 0 ? 'W' : 'E', lon: dms(img.lon),
    direction_ref: 'T', direction: 90.0, focal_length_35mm: 26,
  });
  const bare = phoneJpeg('phone-bare.jpg', { orientation: 1 });
  const ctx = await launch([WEBGPU]);
  const page = await ctx.newPage();
  const w = watch(page);
  const sent = [];
  page.on('request', (r) => sent.push({ url: r.url(), bytes: (r.postDataBuffer() || Buffer.alloc(0)).length }));
  await page.goto(`${origin}/#map=18/${img.lat}/${img.lon}`);
  await waitFor(page, () => window.mapitState && document.querySelector('#map')?.dataset.mapReady === '1' && window.mapitState.maskPose,
    null, 'start');
  check(await waitFor(page, () => !!document.querySelector('#weights-ready'), null, 'weights'), 'weights loaded');
  // 1. Everything from EXIF: placed, turned and upright without a click.
  await page.locator('#own-photo-file').setInputFiles(withExif);
  check(await waitFor(page, () => window.mapitState.ownPhoto && window.mapitState.maskSource === 'overpass' && window.mapitState.prob && window.mapitState.iou,
    null, 'own photo pair'), 'the photo\'s pair appears: photo, OSM mask (Overpass) and prediction with IoU');
  const own = JSON.parse(await state(page, 'ownPhoto'));
  check(own.orientation === 6 && own.width > own.height, `EXIF Orientation 6 applied: stored portrait, shown ${own.width}×${own.height} upright`);
  const pose = (await state(page, 'maskPose')).split(',').map(Number);
  const off = Math.hypot((pose[0] - img.lat) * 111320, (pose[1] - img.lon) * 111320 * Math.cos(img.lat * Math.PI / 180));
  check(off < 0.5 && Math.abs(pose[2] - 90) < 1e-6, `pose from EXIF GPS and GPSImgDirection: ${off.toFixed(2)} m off, heading ${pose[2]}°`);
  check(Math.abs(own.exifFov - 2 * Math.atan(18 / 26) * 180 / Math.PI) < 0.1, `field of view from FocalLengthIn35mmFilm 26 mm: ${own.exifFov.toFixed(1)}°`);
  const firstMask = await page.evaluate(() => [window.mapitState.buildMs, window.mapitState.renderMs]);
  log(`  info first mask after the OSM arrived: styling ${(firstMask[0] ?? 0).toFixed(1)} ms + render ${firstMask[1].toFixed(1)} ms (budget 50 ms; measured, not asserted)`);
  await maskMatchesCli(page, await bytesOf(page, 'osm'), 'own photo');
  await predictionMatchesCli(page, opts.weights, 'own photo, WebGPU in the worker');
  const iou = await state(page, 'iou');
  check(iou && iou.length === 6 && (await page.locator('#iou').isVisible()), `per-class IoU shown: ${iou.map((v) => v.toFixed(3)).join(' ')}`);
  const hash = await page.evaluate(() => location.hash);
  check(/at=/.test(hash) && /fov=/.test(hash) && !/image=/.test(hash), `the URL holds the pose and the field of view, not the photo (${hash})`);
  // The photo (a ~300 KB JPEG) is neither in a URL nor in any request body.
  const biggest = sent.reduce((m, r) => (r.bytes > m.bytes ? r : m), { bytes: 0, url: 'none' });
  check(sent.every((r) => !r.url.includes('phone-exif')) && biggest.bytes < 20000,
    `the photo is never sent anywhere (${sent.length} requests, largest body ${biggest.bytes} B)`);
  await page.screenshot({ path: path.join(opts.out, 'own-photo.png') });
  // The URL reopens the pose (and its OSM mask) without the photo.
  const page2 = await ctx.newPage();
  await page2.goto(`${origin}/${hash}`);
  check(await waitFor(page2, (p) => window.mapitState && window.mapitState.maskSource === 'overpass' && window.mapitState.maskPose,
    null, 'reopened pose'), 'the URL reopens the pose with the OSM mask there');
  const reopened = (await state(page2, 'maskPose')).split(',').map(Number);
  check(Math.abs(reopened[0] - pose[0]) < 1e-6 && Math.abs(reopened[1] - pose[1]) < 1e-6 && Math.abs(reopened[2] - pose[2]) < 0.5
    && !(await state(page2, 'photoId')), `…at the same pose (${reopened.join(', ')}), without the photo`);
  await page2.close();
  // 2. No EXIF position, direction or focal: a click places it, a drag from
  // the camera turns it, the slider sets the field of view.
  await page.locator('#own-photo-file').setInputFiles(bare);
  check(await waitFor(page, () => /No GPS position/.test(document.querySelector('#own-notes')?.textContent || ''), null, 'bare photo'),
    `without EXIF the page asks for the position: "${(await page.locator('#own-notes').textContent()).slice(0, 80)}…"`);
  const exifPose = await state(page, 'maskPose');
  const box = await page.locator('#map canvas.maplibregl-canvas').boundingBox();
  const [cx, cy] = [box.x + box.width / 2, box.y + box.height / 2];
  await page.mouse.click(cx, cy);
  check(await waitFor(page, (old) => window.mapitState.maskSource === 'overpass' && window.mapitState.photoId === 'phone-bare.jpg'
    && window.mapitState.maskPose !== old, exifPose, 'placed by a click'), `a click places it (${await state(page, 'maskPose')})`);
  // A known heading first, so that the drag has to change it.
  await page.locator('#heading').fill('200');
  await waitFor(page, () => Math.abs(+window.mapitState.maskPose.split(',')[2] - 200) < 1, null, 'heading 200');
  // Dragging from the red dot eastwards turns it to look east. The dot is
  // drawn once the map has rendered the new camera; retry until it is.
  let turned = false;
  for (let i = 0; i < 20 && !turned; i++) {
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    await page.mouse.move(cx + 60, cy + 2, { steps: 4 });
    await page.mouse.move(cx + 120, cy, { steps: 4 });
    await page.mouse.up();
    turned = await waitFor(page, () => Math.abs(+window.mapitState.maskPose.split(',')[2] - 90) < 5, null, 'turned', 1500);
  }
  check(turned, `a drag from the camera turns it east (heading ${headingOf(await state(page, 'maskPose')).toFixed(1)}°)`);
  await waitFor(page, () => /^phone-bare\.jpg@/.test(window.mapitState.predictedFor || ''), null, 'the first prediction');
  const before = await bytesOf(page, 'prob');
  await page.locator('#fov').evaluate((e) => { e.value = '80'; e.dispatchEvent(new Event('change', { bubbles: true })); });
  check(await waitFor(page, () => /fov=80/.test(location.hash) && window.mapitState.predictedFor === 'phone-bare.jpg@80.0', null, 'fov'),
    'the field of view control sets 80° (in the URL) and Mapper runs again with that camera');
  const after = await bytesOf(page, 'prob');
  check(maxDiff(before, after) > 0, `…and predicts differently (max |Δp| = ${maxDiff(before, after).toExponential(2)})`);
  await page.locator('#own-close').click();
  check(await waitFor(page, () => !window.mapitState.photoId || !document.querySelector('#own-notes'), null, 'closed'), 'Close my photo leaves the pose');
  check(w.errors.length === 0, `no page errors (${w.errors.slice(0, 3).join(' / ')})`);
  await ctx.close();
}

// Main-thread tasks over 50 ms, from the page's first script on.
async function observeLongTasks(page) {
  await page.addInitScript(() => {
    window.__longtasks = [];
    new PerformanceObserver((l) => {
      for (const e of l.getEntries()) window.__longtasks.push([e.startTime, e.duration]);
    }).observe({ type: 'longtask', buffered: true });
  });
}

// The long tasks that started during the last prediction, and the one that
// started it (it also decoded and prepared the photo, before the prediction).
async function longTasks(page) {
  const r = await page.evaluate(() => {
    const t0 = window.mapitState.predictStart;
    const t1 = t0 + window.mapitState.predictMs;
    return {
      ms: window.mapitState.predictMs,
      during: window.__longtasks.filter(([s]) => s >= t0 && s < t1),
      before: window.__longtasks.filter(([s, d]) => s < t0 && s + d > t0),
    };
  });
  return { ...r, worst: Math.max(0, ...r.during.map(([, d]) => d)) };
}

// dist/ from a host that sends no headers of its own (GitHub Pages): the
// page is not cross-origin isolated, so without its service worker
// (`?isolate=0`) Mapper runs the single-thread relaxed-SIMD worker; with it
// the page reloads once, isolated, and gets its threads.
async function plainHost(origin, shared) {
  const { server: bare, origin: plainOrigin } = await startStatic(Object.create(shared, { plainHost: { value: true } }));
  const ctx = await launch([]);
  try {
    const page = await ctx.newPage();
    await page.goto(`${plainOrigin}/?isolate=0#image=lund-03`);
    check(await predicted(page, 'lund-03', 'prediction, plain host'),
      'served without COOP/COEP (and no service worker), the sample photo is predicted on the CPU');
    const note = await page.locator('#backend').textContent();
    check(await page.evaluate(() => self.crossOriginIsolated) === false && (await state(page, 'threads')) === 1
      && /with relaxed SIMD, on one thread/.test(note) && /threads need a cross-origin isolated page/.test(note),
    `…by the single-thread relaxed-SIMD worker, and the note says why: "${note}"`);
    await predictionMatchesCli(page, opts.weights, 'sample photo, single-thread worker');
    // Safari's case: neither isolated nor relaxed SIMD, the SIMD128 build.
    const p1 = await ctx.newPage();
    await withoutRelaxedSimd(p1);
    await p1.goto(`${plainOrigin}/?isolate=0#image=lund-03`);
    check(await predicted(p1, 'lund-03', 'prediction, SIMD128 alone'),
      'without isolation and relaxed SIMD the sample photo is predicted on the CPU');
    const n1 = await p1.locator('#backend').textContent();
    check(/with SIMD, on one thread/.test(n1) && (await state(p1, 'threads')) === 1, `…by the single-thread SIMD128 worker: "${n1}"`);
    await predictionMatchesCli(p1, opts.weights, 'sample photo, single-thread SIMD128 worker');
    await p1.close();
    // The service worker (isolate.js) adds the headers; boot.js reloads once.
    const p2 = await ctx.newPage();
    await p2.goto(`${plainOrigin}/#image=lund-03`);
    check(await waitFor(p2, () => self.crossOriginIsolated && (window.mapitState?.predictedFor || '').startsWith('lund-03@'), null, 'isolated by the service worker', 300000),
      'the app\'s service worker makes the page cross-origin isolated on a host that sends no headers');
    const want = Math.min(await p2.evaluate(() => navigator.hardwareConcurrency), 8);
    check((await state(p2, 'threads')) === want, `…and the CPU backend gets its ${want} thread(s): "${await p2.locator('#backend').textContent()}"`);
    await predictionMatchesCli(p2, opts.weights, 'sample photo, threads through the service worker');
  } finally {
    await ctx.close();
    bare.close();
  }
}

async function cpuFallback(origin, shared) {
  log('3. WebGPU unavailable: the CPU fallback, in the worker');
  const ctx = await launch([]);
  const page = await ctx.newPage();
  await observeLongTasks(page);
  await page.goto(`${origin}/`);
  await waitFor(page, () => window.mapitState && window.mapitState.maskSource === 'sample', null, 'start');
  await useToken(page, TOKEN);
  await page.goto(`${origin}/#image=${shared.pairId}`);
  await page.reload();
  check(await waitFor(page, (id) => window.mapitState && window.mapitState.photoId === id && window.mapitState.prob, shared.pairId, 'CPU prediction', 300000),
    'a prediction appears without WebGPU');
  check((await state(page, 'backend')) === 'cpu', `…on the CPU, and the page says so: "${await page.locator('#backend').textContent()}"`);
  // Served with dist/_headers' COOP/COEP, the page is cross-origin
  // isolated and runs the worker's threaded build, on as many threads as
  // the browser reports (capped at 8).
  const cores = await page.evaluate(() => navigator.hardwareConcurrency);
  const want = Math.min(cores, 8);
  check(await page.evaluate(() => self.crossOriginIsolated) === true, 'the page is cross-origin isolated (COOP/COEP from dist/_headers)');
  check((await state(page, 'threads')) === want && (want === 1 || new RegExp(`on ${want} threads`).test(await page.locator('#backend').textContent())),
    `…and the CPU backend runs on ${await state(page, 'threads')} thread(s) of ${cores} reported`);
  log(`  info: the worker's wasm memory after the prediction: ${((await state(page, 'memoryBytes')) / 2 ** 20).toFixed(0)} MiB`);
  const cpu = new Float32Array((await bytesOf(page, 'prob')).buffer.slice(0));
  const gpu = new Float32Array(shared.gpuProb.buffer.slice(shared.gpuProb.byteOffset, shared.gpuProb.byteOffset + shared.gpuProb.length));
  let max = 0;
  for (let i = 0; i < cpu.length; i++) max = Math.max(max, Math.abs(cpu[i] - gpu[i]));
  check(cpu.length === 60000 && gpu.length === 60000 && max <= 1e-4, `CPU and WebGPU agree: max |Δp| = ${max.toExponential(2)} over ${cpu.length} values`);
  await page.screenshot({ path: path.join(opts.out, 'cpu-fallback.png') });
  // The forward pass runs in the Mapper worker: during a prediction the
  // page's thread has no task over 200 ms (PerformanceObserver longtask).
  await page.goto(`${origin}/#image=lund-03`);
  check(await predicted(page, 'lund-03', 'sample prediction on the CPU'),
    'a sample photo is predicted on the CPU');
  await predictionMatchesCli(page, opts.weights, 'sample photo, CPU in the worker');
  const withMap = await longTasks(page);
  log(`  info with the map: ${withMap.during.length} long task(s) during the ${withMap.ms.toFixed(0)} ms prediction, longest ${withMap.worst.toFixed(0)} ms `
    + '(MapLibre draws with software WebGL here); the task that loaded the photo and started the prediction: '
    + `${withMap.before.map(([, d]) => `${d.toFixed(0)} ms`).join(', ') || 'none over 50 ms'}`);
  // Without WebGL (no map, the page's SVG overview instead), what is left
  // on the page's thread is the app's own.
  const bare = await launch(['--disable-3d-apis']);
  const p2 = await bare.newPage();
  await observeLongTasks(p2);
  await p2.goto(`${origin}/#image=lund-03`);
  check(await predicted(p2, 'lund-03', 'prediction without WebGL'),
    'without WebGL (no map) the sample photo is predicted on the CPU');
  const lt = await longTasks(p2);
  check(lt.during.every(([, d]) => d <= 200),
    `no main-thread long task over 200 ms during the ${lt.ms.toFixed(0)} ms CPU prediction (${lt.during.length} long tasks, longest ${lt.worst.toFixed(0)} ms)`);
  await bare.close();
  // The worker is built twice (SIMD128, and relaxed SIMD for the browsers
  // that have it, like this Chromium); a browser whose WebAssembly rejects
  // relaxed SIMD gets the SIMD128 build, with the same probabilities.
  check(/with relaxed SIMD/.test(await page.locator('#backend').textContent()),
    `Chromium runs the relaxed-SIMD worker: "${await page.locator('#backend').textContent()}"`);
  const plain = await launch([]);
  const p3 = await plain.newPage();
  await withoutRelaxedSimd(p3);
  await p3.goto(`${origin}/#image=lund-03`);
  check(await predicted(p3, 'lund-03', 'prediction without relaxed SIMD'),
    'without relaxed SIMD the sample photo is predicted on the CPU');
  const note = await p3.locator('#backend').textContent();
  check(/with SIMD/.test(note) && !/relaxed/.test(note) && (await state(p3, 'threads')) === want,
    `…by the threaded SIMD128 worker, on ${want} thread(s): "${note}"`);
  await predictionMatchesCli(p3, opts.weights, 'sample photo, SIMD128 worker');
  await plain.close();
  await plainHost(origin, shared);
  await threadFault(origin, shared);
  // Cancel: the worker stops, a new one gets the weights from the cache.
  // The test model's prediction takes ~250 ms on two threads, less than a
  // round trip to click from here: the page clicks Cancel itself the
  // moment the button appears.
  let cancelled = false;
  for (const id of ['lund-04', 'lund-05', 'lund-06']) {
    await page.evaluate(() => {
      const seen = new MutationObserver(() => {
        const b = document.querySelector('#predict-cancel');
        if (b) {
          seen.disconnect();
          b.click();
        }
      });
      seen.observe(document.body, { childList: true, subtree: true });
    });
    await page.evaluate((i) => { location.hash = `image=${i}`; }, id);
    if (await waitFor(page, () => /Cancelled/.test(document.querySelector('#pred-text')?.textContent || ''), null, 'cancelled', 5000)) {
      cancelled = true;
      break;
    }
  }
  check(cancelled, `Cancel stops a prediction: "${await page.locator('#pred-text').textContent()}"`);
  check(await waitFor(page, () => !!document.querySelector('#weights-ready'), null, 'weights again'), '…and Mapper restarts in a new worker');
  await page.evaluate(() => { location.hash = 'image=lund-07'; });
  check(await predicted(page, 'lund-07', 'after cancel'),
    'the next photo is predicted again');
  await ctx.close();
}

// The threaded worker's pool threads failing, at the three moments that
// differ. A thread that fails to start (here its glue script is missing)
// is heard before the pool is built: the worker runs on one thread and
// says why. A thread that traps once it runs (its job pointer past the end
// of the wasm memory: what a panic or a memory that cannot grow does in a
// thread) may leave the worker's own thread blocked on its work, hearing
// nothing: the thread tells the page, which stops the worker and says why,
// during the weights' load here. And one that fails between predictions
// (told to the page on its channel by the test, as web/thread.js tells a
// trap: a running thread's own event loop is blocked in wasm, so no test
// code can make it trap later): the page says so at once, and the next
// photo's request fails with the same reason instead of waiting on a
// worker that is gone.
async function threadFault(origin, shared) {
  const thread = (name, body) => {
    shared.threadFault = path.join(tmp, name);
    fs.writeFileSync(shared.threadFault, `importScripts('./real-thread.js');
const run = self.onmessage;
const trap = (e) => run({ data: [...e.data.slice(0, 3), 0xfffffff0, ...e.data.slice(4)] });
${body}
`);
  };
  const failure = () => [...document.querySelectorAll('.error, #pred-text')].map((e) => e.textContent).join(' | ');
  const saidThreadFailed = (text) => /A thread of the Mapper worker failed \(mapit-thread-1: /.test(text) && /threads=1/.test(text);
  // A context each: the thread script is not taken from an earlier cache.
  const step = async (body) => {
    const ctx = await launch([]);
    try {
      await body(await ctx.newPage());
    } finally {
      await ctx.close();
    }
  };
  try {
    thread('no-glue-thread.js', "self.onmessage = (e) => run({ data: ['./no-such-glue.js', ...e.data.slice(1)] });");
    await step(async (page) => {
      await page.goto(`${origin}/?threads=2#image=lund-03`);
      check(await predicted(page, 'lund-03', 'prediction, a thread failed to start'),
        'a pool thread that fails to start leaves the worker on one thread, which predicts');
      const note = await page.locator('#backend').textContent();
      check((await state(page, 'threads')) === 1 && /on 1 thread\(s\) \(thread 1 failed to start: mapit-thread-1: /.test(note),
        `…and the note says so: "${note}"`);
      await predictionMatchesCli(page, opts.weights, 'sample photo, the pool fallen back to one thread');
    });

    thread('fault-thread.js', 'self.onmessage = trap;');
    await step(async (page) => {
      await page.goto(`${origin}/?threads=2#image=lund-03`);
      const ok = await waitFor(page, () => /A thread of the Mapper worker failed/.test(document.body.innerText), null, 'a thread failure', 180000);
      const text = await page.evaluate(failure);
      check(ok && saidThreadFailed(text), `a pool thread that traps as it starts stops the worker, and the page says why: "${text}"`);
    });

    // Runs as it should, and tells the test its worker's channel.
    thread('named-thread.js', `self.onmessage = (e) => {
  new BroadcastChannel('e2e-thread-fault').postMessage(e.data[4]);
  return run(e);
};`);
    await step(async (page) => {
      await page.addInitScript(() => {
        window.e2eChannels = [];
        new BroadcastChannel('e2e-thread-fault').onmessage = (m) => window.e2eChannels.push(m.data);
      });
      await page.goto(`${origin}/?threads=2#image=lund-03`);
      check(await predicted(page, 'lund-03', 'prediction on two threads')
        && await waitFor(page, () => window.e2eChannels.length, null, "the worker's channel")
        && (await state(page, 'threads')) === 2, 'a prediction on two threads');
      await page.evaluate(() => new BroadcastChannel(window.e2eChannels[0]).postMessage('mapit-thread-1: failed after a prediction (the test says so)'));
      const told = await waitFor(page, () => /A thread of the Mapper worker failed/.test(document.querySelector('#pred-text')?.textContent || ''), null, 'told of the failure', 60000);
      check(told && saidThreadFailed(await page.locator('#pred-text').textContent()),
        `a pool thread that fails between predictions stops the worker, and the page says so at once: "${await page.evaluate(failure)}"`);
      const started = await state(page, 'predictStart');
      await page.evaluate(() => { location.hash = 'image=lund-04'; });
      const again = await waitFor(page, (t0) => window.mapitState.photoId === 'lund-04' && window.mapitState.predictStart !== t0
        && /A thread of the Mapper worker failed/.test(document.querySelector('#pred-text')?.textContent || ''), started, 'the next request fails', 60000);
      const text = await page.locator('#pred-text').textContent();
      check(again && saidThreadFailed(text) && !((await state(page, 'predictedFor')) || '').startsWith('lund-04@'),
        `…and the next photo's prediction fails at once with the same reason: "${text}"`);
    });
  } finally {
    delete shared.threadFault;
  }
}

async function errors(origin, shared, standin) {
  log('4. errors a visitor can cause or meet');
  const ctx = await launch([WEBGPU]);
  const page = await ctx.newPage();
  const w = watch(page);
  await page.goto(`${origin}/`);
  await waitFor(page, () => window.mapitState && window.mapitState.maskSource === 'sample', null, 'start');
  const img = firstImage();
  const expectError = async (sel, re, what) => {
    const ok = await waitFor(page, ([s, r]) => {
      const e = document.querySelector(s);
      return e && new RegExp(r).test(e.textContent);
    }, [sel, re.source], what, 60000);
    const text = ok ? await page.locator(sel).textContent() : await errorText(page);
    check(ok, `${what}: "${text}"`);
  };
  // A malformed token never leaves the page.
  await useToken(page, 'not-a-token');
  await expectError('.token .error', /not a Mapillary client token/, 'malformed token');
  // A revoked token: Mapillary's own error.
  await useToken(page, 'MLY|revoked|000000000000000000');
  await pickAt(page, img);
  await expectError('#pick-error', /rejected the token/, 'revoked token');
  await page.locator('.forget').click();
  await useToken(page, TOKEN);
  // Rate limit, then the same click works.
  await fault(standin, 'graph', '429');
  await pickAt(page, img);
  await expectError('#pick-error', /rate limit/, 'rate limit (HTTP 429 with the recorded body)');
  const seq = await pickAt(page, img);
  check(await waitFor(page, (n) => window.mapitState.seq > n && window.mapitState.maskSource === 'overpass', seq, 'retry'),
    'after the rate limit, the next click gets the pair');
  // Overpass busy: a 429, then a 504 from its proxy without CORS headers
  // (the page sees only a failed fetch): the page says so, waits, asks again.
  await fault(standin, 'overpass', '429');
  await fault(standin, 'overpass', '504');
  const busySeq = await pickAt(page, img);
  check(await waitFor(page, () => [...document.querySelectorAll('.busy')].some((e) => /Overpass is busy; retrying in 1 s/.test(e.textContent)), null, 'busy note'),
    'a busy Overpass (429, then 504 without CORS) is said to be busy and retried');
  check(await waitFor(page, (n) => window.mapitState.seq > n && window.mapitState.maskSource === 'overpass', busySeq, 'busy retry'),
    'after Overpass was busy, the retries get the pair');
  // Busy for longer than the page's tries: said so, once.
  await fault(standin, 'overpass', '504', 3);
  await pickAt(page, img);
  await expectError('#pick-error', /Overpass API is busy .* after 3 tries/, 'Overpass busy beyond the retries');
  await page.screenshot({ path: path.join(opts.out, 'error-overpass.png') });
  // No images nearby: far from the recorded sequence.
  await pickAt(page, { lat: img.lat + 0.05, lon: img.lon + 0.05 });
  await expectError('#pick-error', /No Mapillary photos within/, 'no images nearby');
  // A place that does not exist.
  await page.locator('.search input').fill('Atlantis');
  await page.locator('.search button').click();
  await expectError('#pick-error', /found no place/, 'place not found');
  // Weights missing.
  shared.config = { ...shared.config, weights: 'weights/missing.safetensors' };
  await page.reload();
  await expectError('#weights-error', /No Mapper weights at/, 'weights missing');
  // …and the app still renders masks and pairs.
  const s2 = await pickAt(page, img);
  check(await waitFor(page, (n) => window.mapitState.seq > n && window.mapitState.maskSource === 'overpass', s2, 'usable'),
    'with no weights the pair still appears');
  check(w.errors.length === 0, `no page errors (${w.errors.slice(0, 3).join(' / ')})`);
  await ctx.close();
}

function budgets(shared) {
  log('5. budgets');
  const dist = path.resolve(opts.dist);
  const files = fs.readdirSync(dist).filter((f) => /\.(wasm|js)$/.test(f)).map((f) => path.join(dist, f));
  const snippets = path.join(dist, 'snippets');
  if (fs.existsSync(snippets)) {
    for (const d of fs.readdirSync(snippets)) for (const f of fs.readdirSync(path.join(snippets, d))) files.push(path.join(snippets, d, f));
  }
  files.push(path.join(dist, 'maplibre-gl/maplibre-gl.js'));
  // A visitor loads the page and one build of the Mapper worker (NAME.js,
  // NAME_bg.wasm, NAME_loader.js; the threaded ones with mapit-thread.js):
  // the budget counts the largest build.
  let page = 0;
  const builds = {};
  for (const f of files) {
    const n = zlib.gzipSync(fs.readFileSync(f), { level: 9 }).length;
    log(`  info ${path.relative(dist, f)}: ${fs.statSync(f).size} B, ${n} B gzipped`);
    const build = path.basename(f).match(/^(mapit-worker[\w-]*?)(_bg\.wasm|_loader\.js|\.js)$/);
    if (build) builds[build[1]] = (builds[build[1]] || 0) + n;
    else page += n;
  }
  const [worst, worker] = Object.entries(builds).sort((a, b) => b[1] - a[1])[0] || ['none', 0];
  const gz = page + worker;
  check(Object.keys(builds).length === 4, `four builds of the Mapper worker: ${Object.keys(builds).join(', ')}`);
  check(gz <= 3 * 1024 * 1024, `wasm + JS gzipped, MapLibre and the largest worker (${worst}) included: ${gz} B (budget 3 MiB)`);
  if (shared.renderMs) {
    const t = shared.renderMs;
    log(`  info render time: median ${t[Math.floor(t.length / 2)].toFixed(1)} ms, max ${t[t.length - 1].toFixed(1)} ms (budget 50 ms; measured, not asserted)`);
  }
}

const shared = { config: null, weights: true, sampleProb: null };
const { server, origin } = await startStatic(shared);
const { proc, base } = await startStandIn();
try {
  for (const [name, f] of [['offline', () => offline(origin, shared)], ['online', () => online(origin, shared, base)],
    ['ranged weights', () => rangedWeights(origin, shared, base)], ['tile token', () => tileToken(origin, shared, base)],
    ['own photo', () => ownPhoto(origin, shared)],
    ['cpu', () => cpuFallback(origin, shared)], ['errors', () => errors(origin, shared, base)], ['budgets', () => budgets(shared)]]) {
    step = name;
    try {
      await f();
    } catch (e) {
      failures++;
      log(`  FAIL ${name} stopped: ${e.stack || e}`);
    }
  }
} finally {
  proc.kill();
  server.close();
  // Its browser profiles and `mapit` outputs: ~140 MB a run.
  fs.rmSync(tmp, { recursive: true, force: true });
}
log(failures ? `${failures} check(s) failed; screenshots in ${opts.out}` : `all checks passed; screenshots in ${opts.out}`);
process.exit(failures ? 1 : 0);
