#!/usr/bin/env bash
# The leaderboard: every method at its own tuned settings (experiments/tuned-REGIME.toml, made
# by `fleetcredit tune` on tuning seeds 1..=3, results/tune_REGIME.csv), on seeds drawn after
# tuning and used once: training seeds 3000..3019, evaluation episodes 3000..3015 (16 per
# fleet). Budgets 80 and 320 episodes (BUDGETS=80 for the first only; SEEDS=3000..3010 for the
# first ten training seeds). The sweep CSV resumes:
# rerun to continue an interrupted run. Run from the repository root (FLEETCREDIT names the
# binary, by default target/release/fleetcredit; OUT the folder written, by default results;
# TUNED the experiment (one REGIME only), by default tuned-REGIME, and TAG a suffix to the files' names;
# JOBS=N trains N runs at once, `--jobs`: the same rows, each run's training seconds then beside
# the others'). Each invocation appends its wall time to leaderboard_time_REGIME.txt, a line
# each: a resumed run's total is their sum. MODULES=a,b trains only those modules into the same
# CSV (the summary, figure and table then hold only them): a later run with every module resumes
# their rows and writes the whole leaderboard.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
BUDGETS=${BUDGETS:-80,320}
SEEDS=${SEEDS:-3000..3020}
OUT=${OUT:-results}
MODULES=${MODULES:-shared,shared-td,coma,difference,mappo,ippo,vdn,qmix,shapley-q}
if [ -n "${TUNED:-}" ] && [ $# -ne 1 ]; then
  echo "TUNED names one experiment: give one REGIME, not $#" >&2
  exit 2
fi
for r in "$@"; do
  n=$r${TAG:-}
  /usr/bin/time -q -a -f "%e s" -o $OUT/leaderboard_time_$n.txt \
    $B sweep --scenario $r --experiment experiments/${TUNED:-tuned-$r}.toml --credit $MODULES \
      --budgets $BUDGETS --seeds $SEEDS --eval-seed 3000 --eval-episodes 16 --jobs ${JOBS:-1} \
      --csv $OUT/leaderboard_$n.csv --summary $OUT/leaderboard_${n}_summary.csv \
      --svg $OUT/leaderboard_$n.svg > $OUT/leaderboard_$n.txt
done
