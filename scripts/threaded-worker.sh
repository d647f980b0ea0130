#!/usr/bin/env bash
# The Mapper worker's threaded build (web/src/worker/pool.rs), which trunk
# cannot make: its std must be rebuilt with atomics (`-Z build-std`, so a
# nightly toolchain, the one scripts/nightly.sh pins) and its module's
# memory is shared.
#
#   scripts/threaded-worker.sh --install   install the pinned nightly (rust-src, wasm32)
#   scripts/threaded-worker.sh             build into $TRUNK_STAGING_DIR (trunk's
#                                          post_build hook, trunk.toml)
#
# As the hook it builds only where the pinned nightly is installed; without
# it the app ships its single-thread builds alone (the page falls back to
# them by itself) and this says so. demo.sh and tests/run.sh install it.
#
# Writes two builds of the worker with the `threads` feature, each as
# NAME.js, NAME_bg.wasm and NAME_loader.js: mapit-worker-threads (SIMD128)
# and mapit-worker-threads-relaxed (with `relaxed-simd` too); and
# mapit-thread.js (each pool thread's script, web/thread.js). Both share
# the std and dependencies built once (relaxed SIMD is a cargo feature of
# the mapper's, not a target feature).
set -euo pipefail
cd "$(dirname "$0")/.."

. scripts/nightly.sh
# The wasm memory's maximum: a shared memory must declare one (rustc's
# default is 1 GiB). 4 GiB is wasm32's whole address space; the browser
# reserves it but commits only what the model grows into
# (docs/performance.md has the measured peak).
MAX_MEMORY=4294967296

if [ "${1:-}" = "--install" ]; then
  nightly_install rust-src wasm32-unknown-unknown
  exit 0
fi

out="${TRUNK_STAGING_DIR:?run by trunk as its post_build hook (trunk.toml)}"
if [ "${TRUNK_PROFILE:-release}" != release ]; then
  exit 0
fi
if ! rustup +"$MAPIT_NIGHTLY" component list --installed 2>/dev/null | grep -q '^rust-src'; then
  echo "threaded worker skipped: $MAPIT_NIGHTLY with rust-src is not installed" \
    "(scripts/threaded-worker.sh --install); the page runs the model on one thread" >&2
  exit 0
fi
# Its own build folder inside the app's (trunk's CARGO_TARGET_DIR, else
# web/target): other flags than the app's builds, whose cache they would
# otherwise invalidate.
target="${CARGO_TARGET_DIR:-$PWD/web/target}/threads"
# Replaces .cargo/config.toml's flags, so +simd128 is repeated here.
# The memory is imported (each thread's instance gets the first one's),
# shared, and the thread-local storage's symbols are exported for
# wasm-bindgen's threads support, which allocates each thread's.
link=""
for arg in --shared-memory --import-memory "--max-memory=$MAX_MEMORY" --export=__wasm_init_tls \
  --export=__tls_size --export=__tls_align --export=__tls_base; do
  link="$link -C link-arg=$arg"
done
export RUSTFLAGS="-C target-feature=+atomics,+bulk-memory,+mutable-globals,+simd128$link"
for build in threads:threads threads-relaxed:threads,relaxed-simd; do
  name="mapit-worker-${build%%:*}"
  CARGO_TARGET_DIR="$target" \
    cargo +"$MAPIT_NIGHTLY" build --locked --quiet --manifest-path web/Cargo.toml \
    --target wasm32-unknown-unknown -Z build-std=std,panic_abort --profile worker \
    --bin mapit-worker --features "${build#*:}"
  wasm-bindgen --target no-modules --no-typescript --out-dir "$out" --out-name "$name" \
    "$target/wasm32-unknown-unknown/worker/mapit-worker.wasm"
  printf 'importScripts("./%s.js");wasm_bindgen("./%s_bg.wasm");' "$name" "$name" >"$out/${name}_loader.js"
done
cp web/thread.js "$out/mapit-thread.js"
