#!/usr/bin/env bash
# The team-size study on the zoned warehouses (each zone warehouse8's floor and task): the
# same modules, settings (experiments/warehouse.toml's, the same for every module) and budget
# per robot at every size, on reporting seeds 4000..4009 used for nothing else, 4 evaluation
# episodes per fleet, the detector knocking out idle robots only. One sweep CSV per scenario
# in results/team_size_zoned/ (resumable: rerun to continue). Run from the repository root;
# FLEETCREDIT names the binary (default target/release/fleetcredit), SIZES the scenarios,
# MODULES the modules; MAIN=0 leaves out that study, DIFFERENCE=0 the difference reward's
# below (DIFFERENCE_SIZES its scenarios), COMA_ZONES=0 COMA's with the zone critic (COMA_ZONES_SIZES),
# COMA_LOCAL=0 COMA's with the zone critic of the zone's own reward (COMA_LOCAL_SIZES),
# SHARED_LOCAL=0 shared-td's with each zone's own reward and value (SHARED_LOCAL_SIZES),
# LOCAL_STEPS=0 both at 256 robots with the critic budget per robot of warehouse8's fleet,
# LOCAL_512=0 both at 512 robots likewise, LOCAL_1024=0 both at 1,024 robots likewise,
# BASELINES=0 VDN's, IPPO's and Shapley-Q's (BASELINES_SIZES), EPISODES=0 the study of episodes
# to a good fleet (EPISODES_SIZES, EPISODES_MODULES), TUNED=0 every module at its own settings
# tuned on warehouse8 (TUNED_SIZES, TUNED_MODULES), TUNED_LARGE=0 the same at 128 and 256
# robots (TUNED_LARGE_SIZES). JOBS=N trains N runs at once (`--jobs`;
# the same rows, each run's training seconds then beside the others'). Each invocation appends
# its wall time to a study's time.txt, a line each.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
SIZES=${SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128,warehouse256}
DIFFERENCE_SIZES=${DIFFERENCE_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64}
MODULES=${MODULES:-shared,shared-td,coma,mappo,qmix}
COMA_ZONES_SIZES=${COMA_ZONES_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128,warehouse256}
COMA_LOCAL_SIZES=${COMA_LOCAL_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128,warehouse256}
SHARED_LOCAL_SIZES=${SHARED_LOCAL_SIZES:-$COMA_LOCAL_SIZES}
BASELINES_SIZES=${BASELINES_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64,warehouse128,warehouse256}
EPISODES_SIZES=${EPISODES_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64}
EPISODES_MODULES=${EPISODES_MODULES:-shared,shared-td,coma,mappo}
TUNED_SIZES=${TUNED_SIZES:-warehouse8,warehouse16-zoned,warehouse32-zoned,warehouse64}
TUNED_LARGE_SIZES=${TUNED_LARGE_SIZES:-warehouse128,warehouse256}
TUNED_MODULES=${TUNED_MODULES:-shared,shared-td,coma,mappo,ippo,vdn,qmix,shapley-q}
OUT=results/team_size_zoned
# study DIR SCENARIOS MODULES BUDGETS [--set ...]: one team-size study into DIR (its CSVs,
# printout, figure and wall time), the seeds and evaluation of every study here.
study() {
  local dir=$1 sizes=$2 modules=$3 budgets=$4
  shift 4
  mkdir -p "$dir"
  /usr/bin/time -q -a -f "%e s" -o "$dir/time.txt" \
    $B team-size --scenarios "$sizes" --credit "$modules" --budgets "$budgets" --seeds 4000..4010 \
      --jobs "${JOBS:-1}" \
      --eval-seed 4000 --eval-episodes 4 --set 'detector.knockouts="candidates"' "$@" \
      --out "$dir" --svg "$dir/team_size.svg" > "$dir/team_size.txt"
}
if [ "${MAIN:-1}" = 1 ]; then
  study $OUT "$SIZES" "$MODULES" 80
fi
# The difference reward with zone-scoped branches (`training.counterfactual_scope = "zone"`:
# each chooser's zone re-simulated alone; the exact branches on warehouse8's one zone), the
# same seeds, budget and evaluation: a study of its own (another settings fingerprint).
if [ "${DIFFERENCE:-1}" = 1 ]; then
  study $OUT/difference_zone "$DIFFERENCE_SIZES" difference 80 \
    --set 'training.counterfactual_scope="zone"'
fi
# COMA with the zone critic (`training.critic_heads = "zones"`: the critic reads the robot's
# zone alone, src/credit/coma.rs), the same seeds, budget and evaluation: a study of its own
# beside the main one's COMA (pymarl's critic reads the whole fleet).
if [ "${COMA_ZONES:-1}" = 1 ]; then
  study $OUT/coma_zones "$COMA_ZONES_SIZES" coma 80 --set 'training.critic_heads="zones"'
fi
# COMA with the zone critic regressing its zone's own part of the team reward
# (`training.critic_heads = "zones-local"`), the same seeds, budget and evaluation.
if [ "${COMA_LOCAL:-1}" = 1 ]; then
  study $OUT/coma_local "$COMA_LOCAL_SIZES" coma 80 --set 'training.critic_heads="zones-local"'
fi
# Its control: shared-td with the same zone's reward and no per-robot credit within the zone
# (`zones-local` for shared-td: each zone's return less a value of the zone's state).
if [ "${SHARED_LOCAL:-1}" = 1 ]; then
  study $OUT/shared_local "$SHARED_LOCAL_SIZES" shared-td 80 --set 'training.critic_heads="zones-local"'
fi
# Both at 256 robots with 16 x 256 / 8 = 512 critic steps an update: the critic's samples per
# robot of warehouse8's fleet (the default 16 steps serve every fleet size).
if [ "${LOCAL_STEPS:-1}" = 1 ]; then
  study $OUT/local_steps512 warehouse256 shared-td,coma 80 \
    --set 'training.critic_heads="zones-local"' --set training.critic_steps=512
fi
# And at 512 robots, with 16 x 512 / 8 = 1024 critic steps.
if [ "${LOCAL_512:-1}" = 1 ]; then
  study $OUT/local_512robots warehouse512 shared-td,coma 80 \
    --set 'training.critic_heads="zones-local"' --set training.critic_steps=1024
fi
# And at 1,024 robots, with 16 x 1024 / 8 = 2048 critic steps.
if [ "${LOCAL_1024:-1}" = 1 ]; then
  study $OUT/local_1024robots warehouse1024 shared-td,coma 80 \
    --set 'training.critic_heads="zones-local"' --set training.critic_steps=2048
fi
# VDN, IPPO and Shapley-Q, the same seeds, budget and evaluation, beside shared's runs again
# (the same rows as the main study's: copy them into baselines/ to skip them), to 256 robots.
if [ "${BASELINES:-1}" = 1 ]; then
  study $OUT/baselines "$BASELINES_SIZES" shared,vdn,ippo,shapley-q 80
fi
# Episodes to a good fleet against team size: the main study's modules on a budget grid, the
# same seeds and evaluation, a study of its own in episodes/ (its 80-episode runs are the main
# study's runs again: the same seeds and settings give the same rows, so the main CSVs' rows of
# these modules may be copied into episodes/ to skip them). Its p-values against shared are
# Holm-adjusted over every budget's. python3 results/team_size_episodes.py tests it.
if [ "${EPISODES:-1}" = 1 ]; then
  study $OUT/episodes "$EPISODES_SIZES" "$EPISODES_MODULES" 10,20,40,80,160,320
fi
# Every module at its own settings tuned on warehouse8, the zones' floor and task
# (experiments/tuned-warehouse8.toml: results/tune.sh warehouse8, tuning seeds 1..=3; not
# re-tuned at any size), the same seeds, budget and evaluation: a study of its own beside the
# main one's (the experiment's settings, the same for every module). At 128 and 256 robots in
# tuned_large/, with the detector's zone scope of those sizes' experiments (warehouse128.toml).
if [ "${TUNED:-1}" = 1 ]; then
  study $OUT/tuned "$TUNED_SIZES" "$TUNED_MODULES" 80 --experiment experiments/tuned-warehouse8.toml
fi
if [ "${TUNED_LARGE:-1}" = 1 ]; then
  study $OUT/tuned_large "$TUNED_LARGE_SIZES" "$TUNED_MODULES" 80 \
    --experiment experiments/tuned-warehouse8.toml --set 'detector.scope="zone"'
fi
