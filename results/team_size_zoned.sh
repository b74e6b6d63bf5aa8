#!/usr/bin/env bash
# The team-size study on the zoned warehouses (each zone warehouse8's floor and task): the
# same modules, settings (experiments/warehouse.toml's, the same for every module) and budget
# per robot at every size, on reporting seeds 4000..4009 used for nothing else, 4 evaluation
# episodes per fleet, the detector knocking out idle robots only. One sweep CSV per scenario
# in results/team_size_zoned/ (resumable: rerun to continue). Run from the repository root;
# FLEETCREDIT names the binary (default target/release/fleetcredit), SIZES the scenarios,
# MODULES the modules; MAIN=0 leaves out that study, DIFFERENCE=0 the difference reward's
# below (DIFFERENCE_SIZES its scenarios), COMA_ZONES=0 COMA's with the zone critic (COMA_ZONES_SIZES).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
SIZES=${SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128,warehouse256}
DIFFERENCE_SIZES=${DIFFERENCE_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64}
MODULES=${MODULES:-shared,shared-td,coma,mappo,qmix}
COMA_ZONES_SIZES=${COMA_ZONES_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128,warehouse256}
OUT=results/team_size_zoned
mkdir -p $OUT
if [ "${MAIN:-1}" = 1 ]; then
  /usr/bin/time -f "%e s" -o $OUT/time.txt \
    $B team-size --scenarios $SIZES --credit $MODULES --budgets 80 --seeds 4000..4010 \
      --eval-seed 4000 --eval-episodes 4 --set 'detector.knockouts="candidates"' \
      --out $OUT --svg $OUT/team_size.svg > $OUT/team_size.txt
fi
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
# COMA with the zone critic (`training.critic_heads = "zones"`: the critic reads the robot's
# zone alone, src/credit/coma.rs), the same seeds, budget and evaluation: a study of its own
# beside the main one's COMA (pymarl's critic reads the whole fleet).
if [ "${COMA_ZONES:-1}" = 1 ]; then
  mkdir -p $OUT/coma_zones
  /usr/bin/time -f "%e s" -o $OUT/coma_zones/time.txt \
    $B team-size --scenarios $COMA_ZONES_SIZES --credit coma --budgets 80 --seeds 4000..4010 \
      --eval-seed 4000 --eval-episodes 4 --set 'detector.knockouts="candidates"' \
      --set 'training.critic_heads="zones"' --out $OUT/coma_zones \
      --svg $OUT/coma_zones/team_size.svg > $OUT/coma_zones/team_size.txt
fi
