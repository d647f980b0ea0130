// What the browser tests and the browser benchmark share (e2e.mjs,
// bench.mjs): Chromium's flags, the static server (scripts/serve.mjs), and
// the files they hand to `mapit` and read back from it.

import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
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

// The static server (content types, `_headers`, dist/ on 127.0.0.1):
// the one `./demo.sh` runs.
export { headersFile, serveDist } from '../../scripts/serve.mjs';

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
