#!/usr/bin/env node
// Loads every page of a site written by `mapit site` in headless Chromium
// and fails on any console error, uncaught exception, dialog (an alert
// would mean escaped text ran as script), failed request, HTTP error,
// broken image or link to a missing file.
//
//   node tests/site/check-site.mjs --site DIR [--root DIR] [--screenshots DIR]
//
// The site is served from a tiny static server on 127.0.0.1 below /site/,
// so app links to an app published beside the site (`--app-url
// '../app/index.html#image={id}'`) resolve to /app/ and are checked for
// their form only; an app copied in with `--app` is crawled as site pages.
// With --root (a site made with `mapit site --link-dataset`, inside or
// beside its dataset), that folder is served instead, the site at its
// place in it, so the pages' links to the dataset's photos and masks are
// followed and must name files of the dataset.
// The overview, a gallery, a sample and the map are then opened again from
// file://. The map is checked three ways: as this browser starts (WebGL or
// not), with WebGL taken away (the SVG fallback must show), and in a
// second browser with SwiftShader's WebGL (MapLibre must draw the points,
// and a place split into tiles of points must get them all loaded).
// Nothing is fetched from the network: the site is built with --no-tiles,
// and links to other hosts are checked for https only.
//
// Chromium is Debian's (`apt-get install chromium`), driven by
// playwright-core, which never downloads a browser of its own.

import { chromium } from 'playwright-core';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

let PREFIX = '/site/';
const MIME = {
  '.html': 'text/html; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.svg': 'image/svg+xml',
  '.png': 'image/png',
  '.jpg': 'image/jpeg',
  '.txt': 'text/plain; charset=utf-8',
};
const ATTRIBUTION = [
  'Imagery © Mapillary contributors (CC BY-SA 4.0)',
  'Map data © OpenStreetMap contributors (ODbL)',
];
const BASE_ARGS = [
  '--headless=new',
  '--no-sandbox',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
];

function parseArgs(argv) {
  const out = { site: null, root: null, screenshots: null, chromium: process.env.CHROMIUM || '/usr/bin/chromium' };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === '--site') out.site = argv[++i];
    else if (a === '--root') out.root = argv[++i];
    else if (a === '--screenshots') out.screenshots = argv[++i];
    else if (a === '--chromium') out.chromium = argv[++i];
    else throw new Error(`unknown argument ${a}`);
  }
  if (!out.site) throw new Error('usage: check-site.mjs --site DIR [--root DIR] [--screenshots DIR] [--chromium PATH]');
  out.site = path.resolve(out.site);
  if (out.root) {
    out.root = path.resolve(out.root);
    const rel = path.relative(out.root, out.site);
    if (rel.startsWith('..') || path.isAbsolute(rel)) throw new Error(`--root ${out.root} does not hold the site ${out.site}`);
    PREFIX = '/' + rel.split(path.sep).filter(Boolean).map(encodeURIComponent).join('/') + '/';
  }
  return out;
}

/** The file of `dir`, served below `prefix`, that a path names, or null outside it. */
function fileIn(dir, prefix, pathname) {
  if (!pathname.startsWith(prefix)) return null;
  let rel;
  try {
    rel = decodeURIComponent(pathname.slice(prefix.length));
  } catch {
    return null;
  }
  if (rel === '') rel = 'index.html';
  const file = path.resolve(dir, rel);
  return file.startsWith(dir + path.sep) ? file : null;
}

/** The site-relative file a served path names, or null outside the site. */
function fileOf(root, pathname) {
  return fileIn(root, PREFIX, pathname);
}

/** The file of the served folder (--root) a path names, or null outside it. */
function servedFile(opts, pathname) {
  return opts.root ? fileIn(opts.root, '/', pathname) : fileOf(opts.site, pathname);
}

function serve(opts) {
  const server = http.createServer((req, res) => {
    const file = servedFile(opts, new URL(req.url, 'http://127.0.0.1').pathname);
    if (!file) {
      res.writeHead(404).end();
      return;
    }
    fs.readFile(file, (err, data) => {
      if (err) {
        res.writeHead(404).end();
        return;
      }
      res.writeHead(200, { 'content-type': MIME[path.extname(file)] || 'application/octet-stream' });
      res.end(data);
    });
  });
  return new Promise((resolve) => {
    server.listen(0, '127.0.0.1', () => resolve({ server, origin: `http://127.0.0.1:${server.address().port}` }));
  });
}

async function launch(opts, extraArgs) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'mapit-site-chromium-'));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: opts.chromium,
    headless: true,
    args: [...BASE_ARGS, ...extraArgs],
    viewport: { width: 1280, height: 900 },
    offline: false,
    // Chromium's own scratch folders (left in /tmp when it is killed) go
    // in the profile, which is removed at the end.
    env: { ...process.env, TMPDIR: dir },
  });
  return { context, dir };
}

/** Opens `url` and gathers what went wrong, plus the page's links and images. */
async function open(context, url, { initScript } = {}) {
  const page = await context.newPage();
  const errors = [];
  if (initScript) await page.addInitScript(initScript);
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(`console error: ${m.text()}`);
  });
  page.on('pageerror', (e) => errors.push(`uncaught exception: ${e.message}`));
  page.on('dialog', (d) => {
    errors.push(`dialog opened (script ran?): ${d.message()}`);
    d.dismiss().catch(() => {});
  });
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()} (${r.failure()?.errorText})`));
  page.on('response', (r) => {
    if (r.status() >= 400) errors.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  await page.goto(url, { waitUntil: 'load' });
  // Lazy pictures load only when scrolled to: load them all.
  await page.evaluate(() => {
    for (const i of document.images) i.loading = 'eager';
  });
  await page.waitForFunction(() => Array.from(document.images).every((i) => i.complete), null, { timeout: 20000 });
  const info = await page.evaluate(() => ({
    broken: Array.from(document.images).filter((i) => i.naturalWidth === 0).map((i) => i.currentSrc || i.src),
    images: document.images.length,
    links: Array.from(document.querySelectorAll('a[href], link[href]')).map((a) => a.href),
    // site.css sets body to flex: the stylesheet loaded and the CSP allowed it.
    styled: getComputedStyle(document.body).display === 'flex',
    footer: document.querySelector('footer') ? document.querySelector('footer').textContent : '',
    csp: document.querySelector('meta[http-equiv="Content-Security-Policy"]')?.content || '',
  }));
  for (const b of info.broken) errors.push(`broken image: ${b}`);
  if (!info.styled) errors.push('the stylesheet did not apply');
  for (const a of ATTRIBUTION) if (!info.footer.includes(a)) errors.push(`footer lacks "${a}"`);
  if (!info.csp.includes("script-src 'self'")) errors.push('no Content-Security-Policy');
  return { page, errors, info };
}

/** Waits until the map page settles: MapLibre drew, or the fallback shows. */
async function mapMode(page) {
  await page.waitForFunction(
    () => document.getElementById('map')?.getAttribute('data-ready') === 'true'
      || !document.getElementById('map-fallback')?.hidden && /unavailable/.test(document.getElementById('map-status')?.textContent || ''),
    null,
    { timeout: 30000 },
  );
  return page.evaluate(() => (document.getElementById('map').getAttribute('data-ready') === 'true' ? 'maplibre' : 'fallback'));
}

async function shot(page, opts, name, fullPage = true) {
  if (!opts.screenshots) return;
  fs.mkdirSync(opts.screenshots, { recursive: true });
  await page.screenshot({ path: path.join(opts.screenshots, name), fullPage });
}

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  const problems = [];
  const note = (where, list) => list.forEach((e) => problems.push(`${where}: ${e}`));
  const { server, origin } = await serve(opts);
  const base = origin + PREFIX;
  const launched = [];
  const counts = { http: 0, file: 0, links: 0, images: 0, external: 0, app: 0, dataset: 0, tiles: 0 };
  let mode = 'unknown';
  let webglMode = 'unknown';
  try {
    const a = await launch(opts, ['--disable-gpu']);
    launched.push(a);
    // Crawl every page reachable from the overview.
    const queue = [base + 'index.html'];
    const seen = new Set(queue);
    const firstOf = {};
    while (queue.length) {
      const url = queue.shift();
      const rel = url.slice(base.length);
      const { page, errors, info } = await open(a.context, url);
      counts.http++;
      counts.images += info.images;
      if (rel === 'map.html') {
        mode = await mapMode(page);
        await shot(page, opts, `map-${mode}.png`, false);
      }
      for (const href of info.links) {
        counts.links++;
        const u = new URL(href);
        if (u.origin === origin && u.pathname.startsWith(PREFIX)) {
          const file = fileOf(opts.site, u.pathname);
          if (!file || !fs.existsSync(file)) {
            errors.push(`link to a missing file: ${href}`);
            continue;
          }
          const target = u.origin + u.pathname;
          if (target.endsWith('.html') && !seen.has(target)) {
            seen.add(target);
            queue.push(target);
          }
        } else if (opts.root && u.origin === origin) {
          // A link from the site to its dataset's files (--link-dataset).
          counts.dataset++;
          const file = servedFile(opts, u.pathname);
          if (!file || !fs.existsSync(file)) errors.push(`link to a missing file of the dataset: ${href}`);
        } else if (u.origin === origin && u.pathname.startsWith('/app/')) {
          counts.app++;
          if (u.pathname !== '/app/index.html' || !/^#image=./.test(u.hash)) errors.push(`odd app link: ${href}`);
        } else if (u.protocol === 'https:') {
          counts.external++;
        } else {
          errors.push(`unexpected link: ${href}`);
        }
      }
      for (const kind of ['gallery/', 'samples/']) {
        if (rel.startsWith(kind) && !firstOf[kind]) {
          firstOf[kind] = rel;
          await shot(page, opts, kind === 'gallery/' ? 'gallery.png' : 'sample.png');
        }
      }
      if (rel === 'index.html') await shot(page, opts, 'overview.png');
      note(rel, errors);
      await page.close();
    }
    if (!firstOf['gallery/'] || !firstOf['samples/']) problems.push('no gallery or sample page reached from the overview');

    // The map without WebGL: the generator's SVG plots instead.
    {
      const noWebGL = () => {
        const get = HTMLCanvasElement.prototype.getContext;
        HTMLCanvasElement.prototype.getContext = function (type, ...rest) {
          return /webgl/i.test(type) ? null : get.call(this, type, ...rest);
        };
      };
      const { page, errors } = await open(a.context, base + 'map.html', { initScript: noWebGL });
      const m = await mapMode(page);
      if (m !== 'fallback') errors.push(`without WebGL the map page shows ${m}, not the fallback`);
      const plots = await page.evaluate(() => Array.from(document.querySelectorAll('#map-fallback img')).filter((i) => i.naturalWidth > 0).length);
      if (plots < 1) errors.push('no position plot shows');
      await shot(page, opts, 'map-no-webgl.png', false);
      note('map.html without WebGL', errors);
      await page.close();
    }

    // The same pages from file://.
    const fileUrl = (rel) => pathToFileURL(path.join(opts.site, rel)).href;
    for (const rel of ['index.html', firstOf['gallery/'], firstOf['samples/'], 'map.html'].filter(Boolean)) {
      const { page, errors, info } = await open(a.context, fileUrl(decodeURIComponent(rel)));
      counts.file++;
      if (rel === 'map.html') await mapMode(page);
      for (const href of info.links) {
        const u = new URL(href);
        const within = pathToFileURL(opts.root || opts.site).pathname + '/';
        if (u.protocol === 'file:' && u.pathname.startsWith(within) && !fs.existsSync(decodeURIComponent(u.pathname))) {
          errors.push(`link to a missing file: ${href}`);
        }
      }
      if (rel === 'index.html') await shot(page, opts, 'overview-file.png', false);
      note(`file://${rel}`, errors);
      await page.close();
    }

    // MapLibre itself, on SwiftShader's software WebGL.
    {
      const b = await launch(opts, ['--enable-unsafe-swiftshader', '--use-angle=swiftshader']);
      launched.push(b);
      const { page, errors } = await open(b.context, base + 'map.html');
      webglMode = await mapMode(page);
      if (webglMode === 'maplibre') {
        const drawn = await page.evaluate(() => document.querySelector('#map canvas.maplibregl-canvas') !== null);
        if (!drawn) errors.push('MapLibre reported ready but there is no canvas');
        // A place of more positions than one points file holds carries an
        // overview and loads its tiles as the view takes them in; the
        // first view holds the whole site, so with every tile loaded (while
        // they stay under the map's budget) every image is shown.
        const tiled = await page.evaluate(() => (window.mapitPoints || []).filter((p) => (p.tiles || []).length).length);
        if (tiled) {
          const all = await page.waitForFunction(
            () => /^(\d+) of \1 images shown/.test(document.getElementById('map-status').textContent),
            null,
            { timeout: 60000 },
          ).then(() => true, () => false);
          const status = await page.evaluate(() => document.getElementById('map-status').textContent);
          counts.tiles = await page.evaluate(() => performance.getEntriesByType('resource')
            .filter((r) => /\/points-[^/]+\/\d+\.js$/.test(r.name)).length);
          if (!all || !counts.tiles) errors.push(`the tiles of ${tiled} tiled place(s) did not all load: "${status}"`);
        }
        // Two frames: the points drawn before the screenshot.
        await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      } else {
        const status = await page.evaluate(() => document.getElementById('map-status').textContent);
        errors.push(`MapLibre did not start with SwiftShader WebGL: ${status}`);
      }
      await shot(page, opts, 'map-webgl.png', false);
      note('map.html with WebGL', errors);
      await page.close();
    }
  } finally {
    for (const l of launched) {
      await l.context.close().catch(() => {});
      fs.rmSync(l.dir, { recursive: true, force: true });
    }
    server.close();
  }
  console.log(
    `site check: ${counts.http} pages over HTTP, ${counts.file} from file://, ${counts.links} links `
    + `(${counts.external} to other hosts, ${counts.app} to the app, ${counts.dataset} to the dataset), ${counts.images} images; `
    + `map as launched: ${mode}, with SwiftShader WebGL: ${webglMode}${counts.tiles ? ` (${counts.tiles} tiles of points loaded)` : ''}`,
  );
  if (opts.screenshots) console.log(`screenshots in ${opts.screenshots}`);
  if (problems.length) {
    console.log(`${problems.length} problems:`);
    for (const p of problems) console.log(`  ${p}`);
    process.exit(1);
  }
  console.log('no problems found');
}

const guard = setTimeout(() => {
  console.error('site check: timed out after 240 s');
  process.exit(2);
}, 240000);
guard.unref();
main().catch((e) => {
  console.error(`site check failed to run: ${e.stack || e}`);
  process.exit(2);
});
