#!/usr/bin/env bash
# Prints the field scenarios' table of docs/config.md: every controller's cross-track p95 and
# max (m, true pose, after the settle time) on each scenario, from `furrow sim --compare`.
# Usage: docs/scenario-table.sh [OUT_DIR]   (needs jq; builds the release binary if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/scenario-table}
laws=xue2018,smc,smc_adaptive,kanayama,pure_pursuit,stanley
[ -x target/release/furrow ] || cargo build --release --quiet
runs=(
  "field-float|configs/field-float.toml|"
  "wet-patch|configs/wet-patch.toml|"
  "at-the-limit (time timing)|configs/at-the-limit.toml|reference.timing=time"
  "at-the-limit (path timing)|configs/at-the-limit.toml|reference.timing=path"
)
printf '| scenario |'; for l in ${laws//,/ }; do printf ' `%s` |' "$l"; done; echo
printf '| --- |'; for _ in ${laws//,/ }; do printf ' --- |'; done; echo
for r in "${runs[@]}"; do
  IFS='|' read -r name config set <<<"$r"
  dir="$out/$(echo "$name" | tr -c 'a-z0-9\n' '_')"
  args=(sim "$config" --out "$dir" --compare "$laws" --quiet)
  [ -n "$set" ] && args+=(--set "$set")
  target/release/furrow "${args[@]}"
  printf '| %s |' "$name"
  for l in ${laws//,/ }; do
    jq -r '.cross_track_error_m | " \(.p95*10000|round/10000) / \(.max*10000|round/10000) |"' \
      "$dir/$l/summary.json" | tr -d '\n'
  done
  echo
done
