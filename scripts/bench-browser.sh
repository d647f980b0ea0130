#!/usr/bin/env bash
# The browser's CPU fallback against native mapit on this machine, in one
# run (#19 §1; the figures go to docs/performance.md):
#
#   scripts/bench-browser.sh [--photos lund-03,lund-04,lund-05] [--threads 1,2]
#
# Builds `mapit` (release), random full-size Mapper weights
# (`--example random_weights`, ~360 MB, kept in target/bench/), the app's
# dist/ (trunk, release), then runs tests/web/bench.mjs in Debian's
# headless Chromium (WebGPU off). Nothing is downloaded besides what
# tests/web/run.sh installs. Takes a few minutes per photo on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
. scripts/web-tools.sh
. scripts/target-dirs.sh
web_tools_install
bash scripts/threaded-worker.sh --install
npm ci --prefix tests/web --no-audit --no-fund --loglevel=error

target="${CARGO_TARGET_DIR:-$PWD/target}"
cargo build --locked --release -p mapit-cli
weights="$target/bench/vitb-random.safetensors"
if [ ! -f "$weights" ]; then
  mkdir -p "$target/bench"
  cargo run --locked --release -p mapit-mapper --example random_weights -- "$weights"
fi
CARGO_TARGET_DIR=$(web_target_dir) trunk --config trunk.toml build --release
node tests/web/bench.mjs --dist dist --mapit "$target/release/mapit" --weights "$weights" "$@"
