#!/usr/bin/env bash
# Fuzzes mapit's hand-written readers with cargo-fuzz (libFuzzer), one target
# at a time on one core. docs/reliability.md has the targets, what each
# checks, and the figures of the last long run.
#
#   fuzz/run.sh --smoke [SECONDS]     build every target, run each from its
#                                     committed corpus for SECONDS (default
#                                     20); fails on the first crash
#   fuzz/run.sh --long TARGET [RUNS] [SECONDS]
#                                     one long run (default 1,000,000
#                                     executions, at most 600 s)
#   fuzz/run.sh --list                the targets
#   fuzz/run.sh --install             only install nightly and cargo-fuzz
#
# Only the fuzz targets use nightly (scripts/nightly.sh's pin); the crates
# build on stable. Build
# products go to ${CARGO_TARGET_DIR}-fuzz (or ~/.cache/mapit/target-fuzz):
# sanitizer flags would invalidate a shared stable cache. Inputs libFuzzer
# finds go to a scratch corpus, never into fuzz/corpus/, so the committed
# seeds stay small; a crash's input is kept under fuzz/artifacts/TARGET/.
set -euo pipefail
cd "$(dirname "$0")"

. ../scripts/target-dirs.sh
. ../scripts/nightly.sh
CARGO_TARGET_DIR=$(fuzz_target_dir)
export CARGO_TARGET_DIR

# What each run may use: an input that makes a reader allocate more than
# this, or take longer than this, is a crash. Length fields must be checked
# against the bytes present, so no seed comes near either limit.
MALLOC_LIMIT_MB=${FUZZ_MALLOC_LIMIT_MB:-256}
RSS_LIMIT_MB=${FUZZ_RSS_LIMIT_MB:-1024}
TIMEOUT_S=${FUZZ_TIMEOUT_S:-10}

install_tools() {
  nightly_install
  if ! cargo +"$MAPIT_NIGHTLY" fuzz --version >/dev/null 2>&1; then
    cargo +"$MAPIT_NIGHTLY" install cargo-fuzz --locked || cargo +"$MAPIT_NIGHTLY" install cargo-fuzz
  fi
}

targets() { cargo +"$MAPIT_NIGHTLY" fuzz list; }

# Runs TARGET from a scratch copy of its corpus with libFuzzer flags "$@",
# libFuzzer's output into $LOG. One process, one job: the default, so no
# -jobs (which would fork and log elsewhere).
LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
run_target() {
  local target=$1
  shift
  local dict=()
  [ -f "dict/$target.dict" ] && dict=(-dict="dict/$target.dict")
  local scratch rc=0
  scratch=$(mktemp -d)
  # The scratch corpus comes first: libFuzzer writes what it finds there.
  nice -n 10 cargo +"$MAPIT_NIGHTLY" fuzz run $BUILD_FLAGS "$target" "$scratch" "corpus/$target" -- \
    -malloc_limit_mb="$MALLOC_LIMIT_MB" -rss_limit_mb="$RSS_LIMIT_MB" -timeout="$TIMEOUT_S" \
    -print_final_stats=1 "${dict[@]}" "$@" >"$LOG" 2>&1 || rc=$?
  rm -rf "$scratch"
  return $rc
}

# The last coverage line and the execution count of the run in $LOG.
summary() {
  local done execs
  done=$(grep -E '^#[0-9]+' "$LOG" | tail -n 1 | grep -oE '^#[0-9]+[[:space:]]+[A-Z]+[[:space:]]+cov: [0-9]+ ft: [0-9]+' || true)
  execs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$LOG" | grep -oE '[0-9]+$' || true)
  echo "${done:-?} execs: ${execs:-?}"
}

# Optimised, with debug assertions and overflow checks: an arithmetic
# overflow on bad input is a finding too.
BUILD_FLAGS="-O -a"

install_tools
case "${1:---smoke}" in
  --install)
    ;;
  --smoke)
    seconds=${2:-20}
    # A smoke run executes each target for seconds: an unoptimised build
    # (debug assertions and overflow checks on, as in the long runs) takes
    # about half as long to compile and still runs thousands of inputs.
    BUILD_FLAGS="--dev"
    start=$(date +%s)
    nice -n 10 cargo +"$MAPIT_NIGHTLY" fuzz build $BUILD_FLAGS
    built=$(date +%s)
    echo "fuzz: built every target in $((built - start)) s"
    for target in $(targets); do
      if run_target "$target" -max_total_time="$seconds"; then
        echo "fuzz: $target ${seconds} s: $(summary)"
      else
        tail -n 60 "$LOG" >&2
        echo "fuzz: $target crashed; its input is under fuzz/artifacts/$target/" >&2
        exit 1
      fi
    done
    echo "fuzz: smoke run done in $(($(date +%s) - start)) s"
    ;;
  --long)
    target=${2:?usage: fuzz/run.sh --long TARGET [RUNS] [SECONDS]}
    rc=0
    run_target "$target" -runs="${3:-1000000}" -max_total_time="${4:-600}" || rc=$?
    tail -n 40 "$LOG"
    echo "fuzz: $target: $(summary) exit $rc"
    exit $rc
    ;;
  --list)
    targets
    ;;
  *)
    sed -n '2,19p' run.sh >&2
    exit 2
    ;;
esac
