// Starts the app. trunk would inject an inline <script>, which the page's
// Content-Security-Policy forbids; trunk.toml's pattern_script puts this
// file's tag in its place, carrying the hashed file names as data attributes.
const tag = document.querySelector("script[data-js][data-wasm]");
const { default: init } = await import(tag.dataset.js);
await init({ module_or_path: tag.dataset.wasm });
