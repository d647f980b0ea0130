#!/usr/bin/env bash
# The browser app's tests (tests/run.sh calls this after the workspace's):
# its unit tests natively, its component tests in Chromium, the trunk build
# of dist/, the size budget, and
# the end-to-end test in headless Chromium against `mapit fixtures serve`.
#
# Installs what a fresh machine lacks (Chromium and chromedriver come from
# Debian, installed by tests/run.sh): trunk 0.21.14 (~11 min cold on 2
# cores with their own release profiles; scripts/web-tools.sh builds them
# faster) and wasm-bindgen-cli 0.2.130 (it must equal web/Cargo.toml's
# pin), both from crates.io into ~/.cargo/bin; the pinned nightly with
# rust-src for the worker's threaded build (scripts/threaded-worker.sh, run
# by trunk as its post_build hook); playwright-core from npm.
# Needs the `mapit` binary with the `fixtures` feature: $MAPIT_BIN, which
# tests/run.sh exports after its one workspace build; run alone, this
# script builds it. The app's lints run with the other lint gates in
# tests/run.sh, before the long tests.
set -euo pipefail
cd "$(dirname "$0")/../.."
export PATH="$HOME/.cargo/bin:$PATH"

. scripts/web-tools.sh
. scripts/target-dirs.sh
web_tools_install
bash scripts/threaded-worker.sh --install
npm ci --prefix tests/web --no-audit --no-fund --loglevel=error

# The e2e test drives `mapit fixtures serve`, which only builds with the
# `fixtures` feature (the shipped binary does not link the stand-in).
if [ -z "${MAPIT_BIN:-}" ]; then
  cargo build --locked -p mapit-cli --features fixtures
  MAPIT_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/mapit"
fi
# The app is its own cargo workspace (scripts/target-dirs.sh).
CARGO_TARGET_DIR=$(web_target_dir)
export CARGO_TARGET_DIR

(cd web && cargo test --locked)
# Component tests in the browser (web/tests/browser.rs): wasm-bindgen-test
# through Debian's chromedriver; web/webdriver.json carries Chromium's flags.
# The Chromium it starts leaves its scratch folders (~100 MB) in TMPDIR
# when it is ended: a folder of ours, removed afterwards whatever happens.
browser_tmp=$(mktemp -d "${TMPDIR:-/tmp}/mapit-web-browser.XXXXXX")
trap 'rm -rf "$browser_tmp"' EXIT
(cd web && TMPDIR="$browser_tmp" CHROMEDRIVER="$(command -v chromedriver)" \
  CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner \
  cargo test --locked --target wasm32-unknown-unknown --test browser)
trunk --config trunk.toml build --release

node tests/web/e2e.mjs \
  --dist dist \
  --mapit "$MAPIT_BIN" \
  --fixtures tests/fixtures \
  --weights crates/mapper/tests/golden/weights.safetensors \
  --checkpoint crates/mapper/tests/golden/weights_trained.ckpt \
  --legacy crates/mapper/tests/golden/weights_legacy.ckpt \
  --out "${MAPIT_ARTIFACTS:-out}/web-e2e"
