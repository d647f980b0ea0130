# Sourced by scripts/threaded-worker.sh and fuzz/run.sh: the one nightly
# toolchain the repository uses, pinned (the crates build on stable; only
# the Mapper worker's threaded build, whose std is rebuilt with atomics,
# and the fuzz targets' libFuzzer build need nightly).
MAPIT_NIGHTLY=nightly-2026-05-20

# Installs it where it is missing, with the components and targets named
# (`rust-src`, `wasm32-unknown-unknown`, ...; none: the minimal profile).
nightly_install() {
  local missing=0 c
  rustup run "$MAPIT_NIGHTLY" rustc --version >/dev/null 2>&1 || missing=1
  for c in "$@"; do
    case "$c" in
      wasm32-*) rustup +"$MAPIT_NIGHTLY" target list --installed 2>/dev/null | grep -qx "$c" || missing=1 ;;
      *) rustup +"$MAPIT_NIGHTLY" component list --installed 2>/dev/null | grep -q "^$c" || missing=1 ;;
    esac
  done
  [ "$missing" = 0 ] && return 0
  local args=(--profile minimal)
  for c in "$@"; do
    case "$c" in
      wasm32-*) args+=(--target "$c") ;;
      *) args+=(--component "$c") ;;
    esac
  done
  rustup toolchain install "$MAPIT_NIGHTLY" "${args[@]}"
}
