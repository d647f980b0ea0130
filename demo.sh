#!/usr/bin/env bash
# The demo: builds the browser app and serves it on the bundled sample data.
#
#   ./demo.sh [--port 8080] [--weights mapper.safetensors]
#
# On a fresh machine it first installs what the build needs (the wasm32
# target, trunk 0.21.14, wasm-bindgen-cli 0.2.130; ~15 min once on 2 cores;
# the pinned nightly for the worker's threaded build, scripts/threaded-worker.sh),
# then builds dist/ and serves it at http://127.0.0.1:PORT/ with a small
# Node static server that sends dist/_headers' COOP/COEP (scripts/serve.mjs).
# Without a Mapillary token (and with --weights) nothing else is contacted:
# the page runs on static/sample/ (Helsinki OSM, Lund photos). With
# --weights (default: static/weights/mapper.safetensors when present), Mapper's
# weights (`mapit weights convert` output) are copied to
# dist/weights/mapper.safetensors and made the page's weights URL; without,
# the page loads MIA's released checkpoint from Hugging Face (by ranges).
set -euo pipefail
cd "$(dirname "$0")"
export PATH="$HOME/.cargo/bin:$PATH"
port=8080
weights=""
while [ $# -gt 0 ]; do
  case "$1" in
    --port) port="$2"; shift 2 ;;
    --weights) weights="$2"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi
. scripts/web-tools.sh
web_tools_install
bash scripts/threaded-worker.sh --install
env -u CARGO_TARGET_DIR trunk --config trunk.toml build --release
if [ -z "$weights" ] && [ -f static/weights/mapper.safetensors ]; then
  weights=static/weights/mapper.safetensors
fi
if [ -n "$weights" ]; then
  mkdir -p dist/weights
  cp "$weights" dist/weights/mapper.safetensors
  # The shipped config points at MIA's release on Hugging Face; the local
  # copy works offline.
  python3 - <<'PY'
import json
with open("dist/config.json") as f:
    c = json.load(f)
c["weights"] = "weights/mapper.safetensors"
with open("dist/config.json", "w") as f:
    json.dump(c, f, indent=2)
PY
fi
echo "mapit demo: open http://127.0.0.1:$port/ (Ctrl-C stops it)"
exec node scripts/serve.mjs dist "$port"
