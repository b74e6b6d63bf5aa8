#!/usr/bin/env bash
# The team-size study on the zoned warehouses (each zone warehouse8's floor and task): the
# same modules, settings (experiments/warehouse.toml's, the same for every module) and budget
# per robot at every size, on reporting seeds 4000..4009 used for nothing else, 4 evaluation
# episodes per fleet, the detector knocking out idle robots only. One sweep CSV per scenario
# in results/team_size_zoned/ (resumable: rerun to continue). Run from the repository root;
# FLEETCREDIT names the binary (default target/release/fleetcredit), SIZES the scenarios,
# MODULES the modules.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
SIZES=${SIZES:-warehouse8,warehouse64}
MODULES=${MODULES:-shared,shared-td,coma,mappo,qmix}
OUT=results/team_size_zoned
mkdir -p $OUT
/usr/bin/time -f "%e s" -o $OUT/time.txt \
  $B team-size --scenarios $SIZES --credit $MODULES --budgets 80 --seeds 4000..4010 \
    --eval-seed 4000 --eval-episodes 4 --set 'detector.knockouts="candidates"' \
    --out $OUT --svg $OUT/team_size.svg > $OUT/team_size.txt
