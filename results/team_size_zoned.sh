#!/usr/bin/env bash
# The team-size study on the zoned warehouses (each zone warehouse8's floor and task): the
# same modules, settings (experiments/warehouse.toml's, the same for every module) and budget
# per robot at every size, on reporting seeds 4000..4009 used for nothing else, 4 evaluation
# episodes per fleet, the detector knocking out idle robots only. One sweep CSV per scenario
# in results/team_size_zoned/ (resumable: rerun to continue). Run from the repository root;
# FLEETCREDIT names the binary (default target/release/fleetcredit), SIZES the scenarios,
# MODULES the modules; DIFFERENCE=0 leaves out the difference reward's study below,
# DIFFERENCE_SIZES its scenarios.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
SIZES=${SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128}
DIFFERENCE_SIZES=${DIFFERENCE_SIZES:-warehouse8,warehouse16-zoned,warehouse64}
MODULES=${MODULES:-shared,shared-td,coma,mappo,qmix}
OUT=results/team_size_zoned
mkdir -p $OUT
/usr/bin/time -f "%e s" -o $OUT/time.txt \
  $B team-size --scenarios $SIZES --credit $MODULES --budgets 80 --seeds 4000..4010 \
    --eval-seed 4000 --eval-episodes 4 --set 'detector.knockouts="candidates"' \
    --out $OUT --svg $OUT/team_size.svg > $OUT/team_size.txt
# The difference reward with zone-scoped branches (`training.counterfactual_scope = "zone"`:
# each chooser's zone re-simulated alone; the exact branches on warehouse8's one zone), the
# same seeds, budget and evaluation: a study of its own (another settings fingerprint).
if [ "${DIFFERENCE:-1}" = 1 ]; then
  mkdir -p $OUT/difference_zone
  /usr/bin/time -f "%e s" -o $OUT/difference_zone/time.txt \
    $B team-size --scenarios $DIFFERENCE_SIZES --credit difference --budgets 80 --seeds 4000..4010 \
      --eval-seed 4000 --eval-episodes 4 --set 'detector.knockouts="candidates"' \
      --set 'training.counterfactual_scope="zone"' --out $OUT/difference_zone \
      --svg $OUT/difference_zone/team_size.svg > $OUT/difference_zone/team_size.txt
fi
