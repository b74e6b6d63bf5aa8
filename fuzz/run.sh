#!/usr/bin/env bash
# A bounded fuzz run of every target (libFuzzer through cargo fuzz, nightly toolchain),
# seeded with the shipped scenarios and layouts: `fuzz/run.sh [SECONDS_PER_TARGET]`.
# Prints each target's run count; exits non-zero if a target finds a crash (the input is
# kept in fuzz/artifacts/TARGET/).
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-60}
export CARGO_TARGET_DIR="${FUZZ_TARGET_DIR:-$HOME/.cache/fleetcredit/fuzz-target}"
corpus=$(mktemp -d)
trap 'rm -rf "$corpus"' EXIT
mkdir -p "$corpus"/{scenario_toml,layout_map,world_ticks,sweep_csv,policy_file}
cp ../scenarios/*.toml "$corpus/scenario_toml/"
for f in ../experiments/*.toml; do cp "$f" "$corpus/scenario_toml/experiment-$(basename "$f")"; done
for f in ../assets/layouts/*.txt; do
  # The small maps only: a zoned warehouse's navigation tables take seconds to build under
  # the sanitizer, and the fuzzer mutates bytes, not fleets.
  [ "$(wc -c < "$f")" -le 4096 ] || continue
  # layout_map: one byte of fleet size, then the map; world_ticks: fleet size, seed, map.
  { printf '\001'; cat "$f"; } > "$corpus/layout_map/$(basename "$f")"
  { printf '\001\007'; cat "$f"; } > "$corpus/world_ticks/$(basename "$f")"
done
head -3 ../results/sweep_warehouse8.csv > "$corpus/sweep_csv/three_rows.csv"
head -1 ../results/sweep_warehouse8.csv > "$corpus/sweep_csv/header.csv"
# Two stored warehouse2 coma fleets (linear actors, and one hidden layer of 3).
cp seeds/policy_file/*.json "$corpus/policy_file/"
for target in scenario_toml layout_map world_ticks sweep_csv policy_file; do
  log="$corpus/$target.log"
  if ! cargo +nightly fuzz run "$target" "$corpus/$target" -- \
      -max_total_time="$seconds" -rss_limit_mb=4096 -timeout=20 > "$log" 2>&1; then
    tail -40 "$log"
    echo "fuzz: $target FAILED"
    exit 1
  fi
  echo "fuzz: $target: $(grep -Eo 'Done [0-9]+ runs in [0-9]+ second' "$log" | tail -1) (no crash, no timeout)"
done
