#!/usr/bin/env bash
# Checks that two builds of `furrow` write the same files, byte for byte, for the same configs:
# `furrow sim` (run.mcap, summary.json), lockstep `furrow run` (summary.json) and `furrow report`
# on the sim log (report.md, report.html, summary.json, parquet/*). The run.mcap of `furrow run`
# is compared record for record by the third-party Python `mcap` reader
# (tests/support/mcap_content.py): its logger closes a chunk at least every second of wall
# time, so its chunk boundaries differ from one run to the next even with the same build.
#
#   tests/same_outputs.sh [BASE_REV]
#
# BASE_REV (default: the commit before the crate restructuring) is built in a git worktree under
# /var/tmp; HEAD is this checkout's release build. FURROW_BASE_BIN=/path/to/furrow skips the
# base build and uses that binary. Exits 1 and names every file that differs.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
base_rev=${1:-2d8ebc7}
work=${FURROW_SAME_DIR:-/var/tmp/furrow-same-outputs}
mkdir -p "$work"

if [[ -n "${FURROW_BASE_BIN:-}" ]]; then
  base_bin=$FURROW_BASE_BIN
else
  tree="$work/base-tree"
  if [[ ! -d "$tree" ]]; then git worktree add --detach "$tree" "$base_rev" >/dev/null; fi
  git -C "$tree" checkout --quiet --detach "$base_rev"
  CARGO_TARGET_DIR="$work/base-target" cargo build --release --quiet --manifest-path "$tree/Cargo.toml" --bin furrow
  base_bin="$work/base-target/release/furrow"
fi
cargo build --release --quiet --bin furrow
new_bin="${CARGO_TARGET_DIR:-$root/target}/release/furrow"

# The Python `mcap` reader, in a virtual environment of its own.
py="$work/venv/bin/python3"
if ! "$py" -c 'import mcap' 2>/dev/null; then
  python3 -m venv "$work/venv"
  "$work/venv/bin/pip" install --quiet -r tests/support/requirements.txt
fi

# Every shipped scenario, and variants that reach every controller, estimator and ground.
cases=()
for c in configs/*.toml; do cases+=("$c"); done
cases+=(
  "configs/field-circle-7m.toml --set controller.kind=smc"
  "configs/field-circle-7m.toml --set controller.kind=kanayama --set estimator.kind=ekf"
  "configs/field-circle-7m.toml --set controller.kind=pure_pursuit --set plant.ground=dry"
  "configs/field-circle-7m.toml --set controller.kind=stanley --set estimator.kind=truth"
  "configs/paper-circle.toml --set controller.switching=sat --set log.compress=false"
  "configs/field-rows.toml --set controller.kind=smc --set gps.dropout_rate_per_min=6 --set gps.dropout_duration_s=1"
)

fail=0
n=0
for case in "${cases[@]}"; do
  n=$((n + 1))
  read -r -a argv <<<"$case"
  for side in base new; do
    bin=$base_bin
    [[ $side == new ]] && bin=$new_bin
    d="$work/$side/$n"
    rm -rf "$d"
    mkdir -p "$d"
    "$bin" sim "${argv[@]}" --out "$d/sim" --quiet
    "$bin" run "${argv[@]}" --out "$d/run" --quiet --prefix "same_${side}_$n"
    "$bin" report "$d/sim/run.mcap" --out "$d/report" --quiet
  done
  while IFS= read -r f; do
    if [[ $f == ./run/run.mcap ]]; then
      if ! cmp -s <("$py" tests/support/mcap_content.py "$work/base/$n/$f") \
        <("$py" tests/support/mcap_content.py "$work/new/$n/$f"); then
        echo "DIFFERS: case $n ($case): $f (records)"
        fail=1
      fi
      continue
    fi
    if ! cmp -s "$work/base/$n/$f" "$work/new/$n/$f"; then
      echo "DIFFERS: case $n ($case): $f"
      fail=1
    fi
  done < <(cd "$work/base/$n" && find . -type f | sort)
  extra=$(diff <(cd "$work/base/$n" && find . -type f | sort) <(cd "$work/new/$n" && find . -type f | sort) || true)
  if [[ -n $extra ]]; then
    echo "DIFFERENT FILE SETS: case $n ($case):"
    echo "$extra"
    fail=1
  fi
  echo "case $n: $case: $(cd "$work/base/$n" && find . -type f | wc -l) files compared"
done
if [[ $fail -ne 0 ]]; then
  echo "outputs differ"
  exit 1
fi
echo "all $n cases: every file byte-identical (furrow run's run.mcap: record for record)"
