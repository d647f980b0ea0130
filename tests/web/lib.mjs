// What the browser tests and the browser benchmark share (e2e.mjs,
// bench.mjs): Chromium's flags, the static server's content types, and the
// files they hand to `mapit` and read back from it.

import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import vm from 'node:vm';
import zlib from 'node:zlib';

// A fresh temporary folder for a run (`mapit-<name>-XXXXXX`), which the
// run removes at its end; Chromium's own scratch folders, which it leaves
// in the temporary folder when it is killed, go in it too (TMPDIR).
export function runScratch(name) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), `mapit-${name}-`));
  process.env.TMPDIR = dir;
  return dir;
}

// Headless Chromium as every step launches it; a step adds its own flags
// (WebGPU on, hosts unresolvable, ...).
export const BASE_ARGS = [
  '--headless=new', '--no-sandbox', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--no-first-run', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
];

// Content types by file extension.
export const TYPES = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.css': 'text/css',
  '.json': 'application/json', '.pbf': 'application/octet-stream', '.jpg': 'image/jpeg', '.png': 'image/png' };

// The headers dist/_headers (web/_headers) gives a path, as a host that
// reads the file sends them: `(path) => ({ name: value, ... })`. The file
// is read by the app's own service worker's parser (dist/isolate.js, run
// here with its event hooks unused), so the tests and the app agree.
export function headersFile(dist) {
  const worker = { self: { addEventListener() {} } };
  vm.runInNewContext(fs.readFileSync(`${dist}/isolate.js`, 'utf8'), worker);
  const rules = worker.parse(fs.readFileSync(`${dist}/_headers`, 'utf8'));
  if (!rules.length) throw new Error(`${dist}/_headers has no rules`);
  return (p) => Object.fromEntries(rules.filter((r) => r.re.test(p))
    .flatMap((r) => r.set.map(([name, value]) => [name.toLowerCase(), value])));
}

// dist/ served on 127.0.0.1 as a static host serves it: `headers(path)`
// adds the host's headers to every answer (see headersFile), `route(path)`
// answers a path itself with `{ json }` or `{ file }` (anywhere on disk), or
// leaves it to dist/ with undefined. Resolves to `{ server, origin }`.
export function serveDist(dist, { headers = () => ({}), route = () => undefined } = {}) {
  const root = path.resolve(dist);
  const server = http.createServer((req, res) => {
    const p = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    const head = (status, h) => res.writeHead(status, { ...headers(p), ...h });
    const own = route(p);
    if (own?.json !== undefined) {
      head(200, { 'content-type': 'application/json' });
      return res.end(JSON.stringify(own.json));
    }
    const file = own?.file ? path.resolve(own.file) : path.join(root, path.normalize(p.endsWith('/') ? `${p}index.html` : p));
    const notFound = () => {
      head(404, { 'content-type': 'text/plain' });
      res.end('Not Found');
    };
    if (!own?.file && !file.startsWith(root + path.sep)) return notFound();
    fs.stat(file, (e, st) => {
      if (e || st.isDirectory()) return notFound();
      head(200, { 'content-type': TYPES[path.extname(file)] || 'application/octet-stream', 'content-length': st.size });
      fs.createReadStream(file).pipe(res);
    });
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () =>
    resolve({ server, origin: `http://127.0.0.1:${server.address().port}` })));
}

// The data of a `.npy` file `mapit` wrote (its header skipped).
export function npyData(file) {
  const b = fs.readFileSync(file);
  const major = b[6];
  const hlen = major === 1 ? b.readUInt16LE(8) : b.readUInt32LE(8);
  return b.subarray((major === 1 ? 10 : 12) + hlen);
}

// A PNG (8-bit RGB) of raw pixels, for `mapit predict`.
const CRC = Array.from({ length: 256 }, (_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
function crc32(buf) {
  let c = 0xffffffff;
  for (const b of buf) c = CRC[(c ^ b) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}
export function png(rgb, w, h) {
  const chunk = (type, data) => {
    const len = Buffer.alloc(4);
    len.writeUInt32BE(data.length);
    const td = Buffer.concat([Buffer.from(type), data]);
    const crc = Buffer.alloc(4);
    crc.writeUInt32BE(crc32(td));
    return Buffer.concat([len, td, crc]);
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(w, 0);
  ihdr.writeUInt32BE(h, 4);
  ihdr.set([8, 2, 0, 0, 0], 8);
  const raw = Buffer.alloc((3 * w + 1) * h);
  for (let y = 0; y < h; y++) rgb.copy(raw, y * (3 * w + 1) + 1, y * 3 * w, (y + 1) * 3 * w);
  return Buffer.concat([Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]), chunk('IHDR', ihdr),
    chunk('IDAT', zlib.deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}

// The largest |a − b| of two little-endian f32 buffers (Infinity when
// their lengths differ).
export const maxDiff = (a, b) => {
  const x = new Float32Array(a.buffer.slice(a.byteOffset, a.byteOffset + a.length));
  const y = new Float32Array(b.buffer.slice(b.byteOffset, b.byteOffset + b.length));
  let m = x.length === y.length ? 0 : Infinity;
  for (let i = 0; i < x.length && i < y.length; i++) m = Math.max(m, Math.abs(x[i] - y[i]));
  return m;
};

// Makes `page` behave as a browser without WebAssembly relaxed SIMD (Safari
// today) where it asks: `WebAssembly.validate` rejects any module with
// `f32x4.relaxed_madd` (0xfd 0x85 0x02), what the app's probe uses, so the
// page starts its SIMD128 worker. Chromium has no switch that turns the
// shipped feature off.
export async function withoutRelaxedSimd(page) {
  await page.addInitScript(() => {
    const validate = WebAssembly.validate;
    WebAssembly.validate = (b) => {
      const u = new Uint8Array(b.buffer || b, b.byteOffset || 0, b.byteLength);
      for (let i = 0; i + 2 < u.length; i++) if (u[i] === 0xfd && u[i + 1] === 0x85 && u[i + 2] === 0x02) return false;
      return validate(b);
    };
  });
}

// What the page exposes for tests (`window.mapitState`): a value, and a
// typed array's bytes as a Buffer.
export const state = (page, key) => page.evaluate((k) => window.mapitState && window.mapitState[k], key);
export const bytesOf = async (page, key) => {
  const a = await page.evaluate((k) => {
    const v = window.mapitState && window.mapitState[k];
    return v ? Array.from(v instanceof Float32Array ? new Uint8Array(v.buffer) : v) : null;
  }, key);
  return a ? Buffer.from(a) : null;
};
