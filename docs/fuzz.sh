#!/usr/bin/env bash
# Runs the fuzz campaign of every parser of outside input and prints one line per parser:
#   fuzz <parser>: <distinct> distinct inputs, <panics> panics, <rejected> rejected, <accepted> accepted, <s> s
# Each campaign is an ignored test in the crate that owns the parser (see docs/fuzzing.md);
# it fails on any panic or failed invariant. FURROW_FUZZ_INPUTS sets the distinct inputs per
# parser (default 1000000).
# Usage: docs/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/.."
status=0
run() {
  local out
  if ! out=$(cargo test --release --quiet "$@" -- --ignored fuzz_campaign --nocapture --test-threads 1 2>&1); then
    status=1
    echo "$out" | grep -vE '(fuzz [A-Za-z]|first panic)' >&2
  fi
  # The test harness may print its progress on the same line, before ours.
  echo "$out" | grep -oE '(fuzz [A-Za-z]|first panic).*' || true
}
run -p furrow-hw-io --lib
run -p furrow-control --lib
run -p furrow-analysis --test fuzz_mcap
exit $status
