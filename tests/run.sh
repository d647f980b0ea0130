#!/usr/bin/env bash
# The whole test suite, exactly as CI runs it (.ci/run calls this script).
# On a fresh machine with only the Rust toolchain and Python it installs what
# it needs first: the wasm32 target, and NumPy, pandas and pyarrow (used to
# check that the .npy and .parquet files load as MIA's Python code loads
# them).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi
if ! python3 -c "import numpy, pandas, pyarrow" 2>/dev/null; then
  python3 -m pip install --quiet --disable-pip-version-check numpy pandas pyarrow
fi

# The sans-I/O crates must build for the browser.
cargo build --locked --target wasm32-unknown-unknown \
  -p mapit-core -p mapit-osm -p mapit-bev -p mapit-mapillary -p mapit-table
cargo build --locked --target wasm32-unknown-unknown -p mapit-mapper --no-default-features

cargo test --locked --workspace --all-targets
cargo test --locked --workspace --doc
