#!/usr/bin/env bash
# The leaderboard: every method at its own tuned settings (experiments/tuned-REGIME.toml, made
# by `fleetcredit tune` on tuning seeds 1..=3, results/tune_REGIME.csv), on seeds drawn after
# tuning and used once: training seeds 3000..3019, evaluation episodes 3000..3015 (16 per
# fleet). Budgets 80 and 320 episodes. The sweep CSV resumes: rerun to continue an interrupted
# run. Run from the repository root (FLEETCREDIT names the binary; by default
# target/release/fleetcredit).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
MODULES=shared,shared-td,coma,difference,mappo,ippo,vdn,qmix,shapley-q
for r in "$@"; do
  /usr/bin/time -f "%e s" -o results/leaderboard_time_$r.txt \
    $B sweep --scenario $r --experiment experiments/tuned-$r.toml --credit $MODULES \
      --budgets 80,320 --seeds 3000..3020 --eval-seed 3000 --eval-episodes 16 \
      --csv results/leaderboard_$r.csv --summary results/leaderboard_${r}_summary.csv \
      --svg results/leaderboard_$r.svg > results/leaderboard_$r.txt
done
