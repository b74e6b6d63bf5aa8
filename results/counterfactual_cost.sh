#!/usr/bin/env bash
# What the exact difference reward costs against team size on the zoned warehouses (and
# warehouse32): `bench` trains `shared` and `difference` for a few episodes at the default
# horizon (branches to the episode's end) and counts the decisions re-simulated per decision
# played. Run from the repository root; FLEETCREDIT names the binary.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
for spec in warehouse8:8 warehouse32:8 warehouse64:4 warehouse128:2; do
  s=${spec%%:*}; budget=${spec##*:}
  echo "== $s (training runs of $budget episodes)"
  "$B" bench --scenario "$s" --credit shared,difference --budgets "$budget" --repeats 1 \
    | grep -E "training run|re-simulates"
done
# The learners without re-simulation at 256 to 1,024 robots (training runs of 2 episodes).
for s in warehouse256 warehouse512 warehouse1024; do
  echo "== $s (training runs of 2 episodes)"
  "$B" bench --scenario "$s" --credit shared,shared-td,coma,mappo,ippo,vdn,qmix,shapley-q \
    --budgets 2 --repeats 1 | grep -E "training run"
done
# Zone-scoped branches (training.counterfactual_scope = "zone": the chooser's zone re-simulated
# alone) against the exact ones, one thread.
for spec in warehouse64:4:zone warehouse64:4:fleet warehouse128:2:zone warehouse128:2:fleet warehouse256:2:zone; do
  IFS=: read -r s budget scope <<< "$spec"
  echo "== $s (training runs of $budget episodes, one thread), counterfactual_scope = \"$scope\""
  RAYON_NUM_THREADS=1 "$B" bench --scenario "$s" --credit shared,difference --budgets "$budget" \
    --repeats 1 --set "training.counterfactual_scope=\"$scope\"" | grep -E "training run|re-simulates"
done
# COMA with the zone critic (training.critic_heads = "zones") at 512 and 1,024 robots, one thread.
for s in warehouse512 warehouse1024; do
  echo "== $s (training runs of 2 episodes, one thread), critic_heads = \"zones\""
  RAYON_NUM_THREADS=1 "$B" bench --scenario "$s" --credit shared,coma --budgets 2 --repeats 1 \
    --set 'training.critic_heads="zones"' | grep -E "training run"
done
