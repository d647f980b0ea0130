// The app's service worker, for hosts that cannot send the headers in
// _headers (GitHub Pages, a plain file server): it serves the app's own
// files with those headers added, which makes the page cross-origin
// isolated from its second load on (boot.js registers it and reloads once).
// It adds headers only: requests go to the network as the page made them,
// nothing is cached, and other origins' responses pass untouched (under
// COEP they must be CORS responses, as all of the app's are).
let rules;
const headers = () => (rules ||= fetch('./_headers').then((r) => (r.ok ? r.text() : '')).then(parse, () => []));

// `_headers`: a line starting with "/" opens a path pattern ("*" matches
// anything), compiled here once rather than on every request; indented
// "Name: value" lines below it are its headers. A pattern is relative to
// the service worker's folder (the app's root).
function parse(text) {
  const out = [];
  for (const line of text.split('\n')) {
    if (line.startsWith('/')) {
      const glob = line.trim().replace(/[.+?^${}()|[\]\\]/g, '\\$&').replace(/\*/g, '.*');
      out.push({ re: new RegExp(`^${glob}$`), set: [] });
    } else if (/^\s+\S/.test(line) && out.length && line.includes(':')) {
      const i = line.indexOf(':');
      out.at(-1).set.push([line.slice(0, i).trim(), line.slice(i + 1).trim()]);
    }
  }
  return out;
}

self.addEventListener('install', () => self.skipWaiting());
self.addEventListener('activate', (e) => e.waitUntil(self.clients.claim()));
self.addEventListener('fetch', (e) => {
  const url = new URL(e.request.url);
  const base = new URL('./', self.location).pathname;
  if (url.origin !== self.location.origin || !url.pathname.startsWith(base)) return;
  e.respondWith((async () => {
    const [r, list] = await Promise.all([fetch(e.request), headers()]);
    // Opaque and redirect responses cannot be rebuilt; the status 0 ones.
    if (r.status === 0 || r.type === 'opaqueredirect') return r;
    const path = `/${url.pathname.slice(base.length)}`;
    const h = new Headers(r.headers);
    for (const rule of list) if (rule.re.test(path)) for (const [k, v] of rule.set) h.set(k, v);
    return new Response(r.body, { status: r.status, statusText: r.statusText, headers: h });
  })());
});
