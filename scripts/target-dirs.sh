# Sourced by tests/run.sh, tests/web/run.sh and fuzz/run.sh: where the two
# cargo workspaces besides the root one keep their build products. The root
# workspace uses $CARGO_TARGET_DIR (CI: ~/.cache/mapit/target, outside the
# clone, so later runs start warm) or target/; the others sit beside it,
# since their flags (wasm32, sanitizers) would invalidate a shared cache.
mapit_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

# The browser app (web/).
web_target_dir() {
  if [ -n "${CARGO_TARGET_DIR:-}" ]; then
    echo "$CARGO_TARGET_DIR-web"
  else
    echo "$mapit_root/web/target"
  fi
}

# The fuzz targets (fuzz/).
fuzz_target_dir() {
  if [ -n "${CARGO_TARGET_DIR:-}" ]; then
    echo "$CARGO_TARGET_DIR-fuzz"
  else
    echo "$HOME/.cache/mapit/target-fuzz"
  fi
}
