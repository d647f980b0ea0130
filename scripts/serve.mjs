// A built app folder (dist/) served on 127.0.0.1 as a static host serves
// it, sending what the folder's `_headers` says (COOP/COEP, so the page is
// cross-origin isolated and Mapper's CPU fallback gets its threads):
//
//     node scripts/serve.mjs DIR PORT
//
// `./demo.sh` runs it; the browser tests and the benchmark import it
// (tests/web/lib.mjs), so they test the server the demo uses. `_headers`
// is read by the app's own service worker's parser (DIR/isolate.js), the
// one reader of that file besides the hosts'.

import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import vm from 'node:vm';

// Content types by file extension.
const TYPES = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.css': 'text/css',
  '.json': 'application/json', '.pbf': 'application/octet-stream', '.jpg': 'image/jpeg', '.png': 'image/png',
  '.svg': 'image/svg+xml', '.txt': 'text/plain', '.ico': 'image/x-icon' };

// The headers dist/_headers (web/_headers) gives a path, as a host that
// reads the file sends them: `(path) => ({ name: value, ... })`. The file
// is read by the app's own service worker's parser (dist/isolate.js, run
// here with its event hooks unused), so the server and the app agree.
export function headersFile(dist) {
  const worker = { self: { addEventListener() {} } };
  vm.runInNewContext(fs.readFileSync(`${dist}/isolate.js`, 'utf8'), worker);
  const rules = worker.parse(fs.readFileSync(`${dist}/_headers`, 'utf8'));
  if (!rules.length) throw new Error(`${dist}/_headers has no rules`);
  return (p) => Object.fromEntries(rules.filter((r) => r.re.test(p))
    .flatMap((r) => r.set.map(([name, value]) => [name.toLowerCase(), value])));
}

// dist/ served on 127.0.0.1 (`port`: 0 picks a free one): `headers(path)`
// adds the host's headers to every answer (see headersFile), `route(path)`
// answers a path itself with `{ json }` or `{ file }` (anywhere on disk), or
// leaves it to dist/ with undefined. Resolves to `{ server, origin }`.
export function serveDist(dist, { headers = () => ({}), route = () => undefined, port = 0 } = {}) {
  const root = path.resolve(dist);
  const server = http.createServer((req, res) => {
    let p;
    try {
      p = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    } catch {
      res.writeHead(400, { 'content-type': 'text/plain' });
      return res.end('Bad Request');
    }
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
      if (req.method === 'HEAD') return res.end();
      fs.createReadStream(file).pipe(res);
    });
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(port, '127.0.0.1', () =>
      resolve({ server, origin: `http://127.0.0.1:${server.address().port}` }));
  });
}

if (import.meta.url === pathToFileURL(process.argv[1] || '').href) {
  const [dir, port] = process.argv.slice(2);
  if (!dir || !/^\d+$/.test(port || '')) {
    console.error('usage: node scripts/serve.mjs DIR PORT');
    process.exit(2);
  }
  serveDist(dir, { headers: headersFile(dir), port: Number(port) }).then(
    ({ origin }) => console.error(`serving ${path.resolve(dir)} at ${origin}/`),
    (e) => {
      console.error(`cannot serve ${dir} on port ${port}: ${e.message}`);
      process.exit(1);
    },
  );
}
