// Starts the app. trunk would inject an inline <script>, which the page's
// Content-Security-Policy forbids; trunk.toml's pattern_script puts this
// file's tag in its place, carrying the hashed file names as data attributes.
//
// Where the host sent no COOP/COEP headers (_headers), the page is not
// cross-origin isolated and Mapper's CPU fallback runs on one thread: the
// app's service worker (isolate.js) then adds them, and the page reloads
// once it controls the page. `?isolate=0` turns this off.
const isolate = !self.crossOriginIsolated && 'serviceWorker' in navigator && self.isSecureContext
  && !/[?&]isolate=0(&|$)/.test(location.search);
if (isolate) {
  const tried = sessionStorage.getItem('mapit-isolate');
  navigator.serviceWorker.register('./isolate.js').then(async (reg) => {
    await navigator.serviceWorker.ready;
    // Once per session: a browser that ignores the headers (or a host
    // that strips them) must not reload forever.
    if (!tried && (navigator.serviceWorker.controller || reg.active)) {
      sessionStorage.setItem('mapit-isolate', '1');
      location.reload();
    }
  }, (e) => console.warn(`mapit: no service worker (${e}); Mapper runs on one thread`));
}
const tag = document.querySelector("script[data-js][data-wasm]");
const { default: init } = await import(tag.dataset.js);
await init({ module_or_path: tag.dataset.wasm });
