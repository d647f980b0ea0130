#!/usr/bin/env bash
# The whole test suite, exactly as CI runs it (.ci/run calls this script).
# On a fresh machine with only the Rust toolchain, Python and Node it installs
# what it needs first: the wasm32 target; NumPy, pandas and pyarrow (to check
# that the .npy and .parquet files load as MIA's Python code loads them),
# Pillow (to write photos with EXIF as a phone does), kubernetes-validate
# (the Kubernetes API schemas, for deploy/k8s), moto and boto3 (a local
# S3-compatible server and S3's own client, for the object-store test);
# Mesa's software Vulkan driver (lavapipe), on which the wgpu backend's tests
# run when the machine has no GPU; Chromium and playwright-core (npm) for the
# dataset site's and the browser app's tests; trunk and wasm-bindgen-cli
# (crates.io) for the browser app (tests/web/run.sh); Slurm and munge
# (Debian's slurm-wlm, munge) for the sharded job's test on a real
# one-node cluster (tests/slurm/run.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

# Every phase prints the seconds since the start, so a slow run shows where
# its time went (docs/performance.md keeps the measured figures).
t0=$SECONDS
step() { echo "== [$((SECONDS - t0)) s] $*"; }
step "installing what is missing"
. scripts/target-dirs.sh

# The build tools of the fuzz targets (cargo-fuzz) and of the browser app
# (trunk, wasm-bindgen-cli, the pinned nightly of the worker's threaded
# build) take minutes to install and need nothing from the steps below, so
# they build in the background while the packages download and the
# workspace compiles; the fuzz step waits for them.
tools_log=$(mktemp)
( . scripts/web-tools.sh && web_tools_install && bash scripts/threaded-worker.sh --install \
  && ./fuzz/run.sh --install ) >"$tools_log" 2>&1 &
tools_pid=$!
wait_for_tools() {
  if ! wait "$tools_pid"; then
    cat "$tools_log" >&2
    echo "error: installing cargo-fuzz, trunk or wasm-bindgen-cli failed (log above)" >&2
    exit 1
  fi
  tail -n 3 "$tools_log"
  rm -f "$tools_log"
}

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi
if ! python3 -c "import numpy, pandas, pyarrow, polars, PIL, yaml, kubernetes_validate, moto.server, boto3" 2>/dev/null; then
  python3 -m pip install --quiet --disable-pip-version-check numpy pandas pyarrow polars pillow pyyaml kubernetes-validate "moto[server]" boto3
fi

if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null
  else
    echo "warning: no lavapipe; install mesa-vulkan-drivers to run the GPU tests" >&2
  fi
fi
# Headless Chromium (Debian's) and playwright-core drive the dataset site's
# and the browser app's tests, chromedriver the app's wasm-bindgen tests; no
# tool downloads a browser of its own.
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
  else
    echo "warning: no chromium; the site's browser test will be skipped" >&2
  fi
fi
npm ci --prefix tests/site --no-audit --no-fund --loglevel=error
# A real Slurm (slurmctld, slurmd, sbatch) and munge for deploy/slurm's test.
if ! command -v sbatch >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
  else
    echo "error: the Slurm test needs slurm-wlm and munge (apt, as root)" >&2
    exit 1
  fi
fi

# The GPU tests fail instead of skipping when they find no adapter.
if ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  export MAPIT_REQUIRE_GPU=1
fi

# Lint gates first: they take minutes, the tests below most of an hour, so
# a lint error fails early.
step "cargo fmt --check (workspace, web/ and fuzz/)"
cargo fmt --all --check
(cd web && cargo fmt --check)
(cd fuzz && cargo fmt --check)
# No module of any crate, or of the app, imports one that imports it back.
step "import cycles (scripts/import-cycles.py)"
python3 scripts/import-cycles.py crates/*/src web/src

# The sans-I/O crates must compile for the browser (a check: the app's
# own build in tests/web/run.sh links them for wasm32 for real).
step "wasm32 checks of the sans-I/O crates"
cargo check --locked --target wasm32-unknown-unknown \
  -p mapit-core -p mapit-osm -p mapit-bev -p mapit-mapillary -p mapit-photo
cargo check --locked --target wasm32-unknown-unknown -p mapit-mapper --no-default-features
cargo check --locked --target wasm32-unknown-unknown -p mapit-mapper --no-default-features --features wgpu
# The relaxed-SIMD matrix tile exists only in this build (the app's second
# worker): linted here, where nothing else compiles it.
cargo clippy --locked --target wasm32-unknown-unknown -p mapit-mapper --no-default-features \
  --features relaxed-simd --quiet -- -D warnings

# Without the `fixtures` feature: the binary mapit ships is linted as it
# ships (the tests below build it with the feature).
step "clippy (workspace)"
cargo clippy --locked --workspace --all-targets --quiet -- -D warnings
# The app, for the browser target it ships on (all targets, so its tests
# are linted too). It is its own cargo workspace with its own build folder.
step "clippy (browser app, wasm32)"
(cd web && CARGO_TARGET_DIR="$(web_target_dir)" \
  cargo clippy --locked --target wasm32-unknown-unknown --all-targets --quiet -- -D warnings)
# The relaxed-SIMD worker binary builds only with its feature; the threaded
# worker's code (src/worker/pool.rs) only with `threads` (stable checks it:
# only its real build needs nightly's std with atomics).
(cd web && CARGO_TARGET_DIR="$(web_target_dir)" \
  cargo clippy --locked --target wasm32-unknown-unknown --bins --features relaxed-simd --quiet -- -D warnings)
(cd web && CARGO_TARGET_DIR="$(web_target_dir)" \
  cargo clippy --locked --target wasm32-unknown-unknown --bins --features threads,relaxed-simd --quiet -- -D warnings)
# The fuzz targets are a workspace of their own too; stable clippy checks
# them (only their build for libFuzzer needs nightly).
step "clippy (fuzz targets)"
(cd fuzz && CARGO_TARGET_DIR="$(fuzz_target_dir)" \
  cargo clippy --locked --all-targets --quiet -- -D warnings)
# Crate docs are part of the product: broken links fail the build.
step "cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --locked --no-deps --workspace --quiet

# One build of everything, `mapit` included: with the `fixtures` feature
# (`mapit fixtures serve`, the local stand-in), as the Slurm, Kubernetes,
# S3 and browser tests below need it. The doctests reuse the same build.
step "cargo test (workspace, all targets)"
cargo test --locked --workspace --all-targets --features mapit-cli/fixtures
step "doctests"
cargo test --locked --workspace --doc --features mapit-cli/fixtures
export MAPIT_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/mapit"

# The sharded job on a real one-node Slurm cluster: set-up, a 3-task array
# and the finalize job, compared with one unsharded run.
step "Slurm: deploy/slurm against the stand-in (tests/slurm/run.sh)"
./tests/slurm/run.sh "$MAPIT_BIN"
# Kubernetes without a cluster: the manifests against the API schema, and
# the Jobs' own arguments run here for every completion index.
step "Kubernetes: deploy/k8s checked and dry-run (tests/k8s/check.py)"
python3 tests/k8s/check.py "$MAPIT_BIN"
# The same job into an S3-compatible store (moto's server), one shard killed
# with SIGKILL and taken over from a fresh work folder: object by object the
# files of one run on disk.
step "object store: shards into s3:// (tests/s3/check.py)"
python3 tests/s3/check.py "$MAPIT_BIN"

# Every hand-written reader runs under libFuzzer from its committed corpus
# (nightly, for the fuzz targets only): a new panic fails CI.
step "fuzz smoke (fuzz/run.sh)"
wait_for_tools
./fuzz/run.sh --smoke 10

# The browser app: its own cargo workspace, built by trunk and tested end to
# end in headless Chromium against `mapit fixtures serve`.
step "browser app (tests/web/run.sh)"
./tests/web/run.sh
step "done"
