#!/usr/bin/env bash
# Each method's own settings on a regime: `fleetcredit tune` with 8 trials per method, tuning
# seeds 1..=3, 80 training episodes per trial, 4 evaluation episodes per fleet. Writes
# experiments/tuned-REGIME.toml (the leaderboard's settings) and results/tune_REGIME.{csv,txt}.
# The CSV resumes: rerun to continue an interrupted tune (with every run there, it trains
# nothing and writes the same choice). Each invocation appends its wall time to
# tune_REGIME_time.txt, a line each: a resumed tune's total is their sum.
# Run from the repository root (FLEETCREDIT names the binary, by default
# target/release/fleetcredit; OUT the folder of the CSV and printout, by default results;
# TUNED the experiment written (one REGIME only), by default tuned-REGIME: `TUNED=tuned-at32-warehouse32-mixed`
# tunes at 32 robots beside the shipped tuned-warehouse32-mixed, which transfers the settings
# tuned at 8).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
OUT=${OUT:-results}
MODULES=shared,shared-td,coma,difference,mappo,ippo,vdn,qmix,shapley-q
if [ -n "${TUNED:-}" ] && [ $# -ne 1 ]; then
  echo "TUNED names one experiment: give one REGIME, not $#" >&2
  exit 2
fi
for r in "$@"; do
  /usr/bin/time -q -a -f "%e s" -o $OUT/tune_${r}_time.txt \
    $B tune --scenario $r --credit $MODULES --trials 8 --seeds 1..=3 --budgets 80 \
      --eval-episodes 4 --out experiments/${TUNED:-tuned-$r}.toml --csv $OUT/tune_$r.csv > $OUT/tune_$r.txt
done
