#!/usr/bin/env bash
# The leaderboard: every method at its own tuned settings (experiments/tuned-REGIME.toml, made
# by `fleetcredit tune` on tuning seeds 1..=3, results/tune_REGIME.csv), on seeds drawn after
# tuning and used once: training seeds 3000..3019, evaluation episodes 3000..3015 (16 per
# fleet). Budgets 80 and 320 episodes (BUDGETS=80 for the first only; SEEDS=3000..3010 for the
# first ten training seeds). The sweep CSV resumes:
# rerun to continue an interrupted run. Run from the repository root (FLEETCREDIT names the
# binary, by default target/release/fleetcredit; OUT the folder written, by default results;
# JOBS=N trains N runs at once, `--jobs`: the same rows, each run's training seconds then beside
# the others').
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
BUDGETS=${BUDGETS:-80,320}
SEEDS=${SEEDS:-3000..3020}
OUT=${OUT:-results}
MODULES=shared,shared-td,coma,difference,mappo,ippo,vdn,qmix,shapley-q
for r in "$@"; do
  /usr/bin/time -f "%e s" -o $OUT/leaderboard_time_$r.txt \
    $B sweep --scenario $r --experiment experiments/tuned-$r.toml --credit $MODULES \
      --budgets $BUDGETS --seeds $SEEDS --eval-seed 3000 --eval-episodes 16 --jobs ${JOBS:-1} \
      --csv $OUT/leaderboard_$r.csv --summary $OUT/leaderboard_${r}_summary.csv \
      --svg $OUT/leaderboard_$r.svg > $OUT/leaderboard_$r.txt
done
