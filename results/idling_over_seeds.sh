#!/usr/bin/env bash
# Run from the repository root: results/idling_over_seeds.sh DIR > results/idling_over_seeds.txt
# (FLEETCREDIT names the binary; by default target/release/fleetcredit). About 4 minutes.
# Per regime and training seed: the main job at 80 episodes, shared, coma and difference, no
# reference fleets, JSON kept; then the costs/helps split of the flagged robots over seeds.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
out=$1
mkdir -p "$out"
for r in warehouse8-lowload warehouse8-mixed; do
  for s in $(seq 1000 1009); do
    $B --scenario $r --credit shared,coma,difference --budgets 80 --seeds $s --eval-seed 1000 \
      --set 'references=[]' --json "$out/$r-$s.json" > /dev/null 2>&1
  done
done
python3 - "$out" <<'PY'
import json, sys, glob, os
out = sys.argv[1]
print("flagged robots over training seeds 1000..1009 (80 episodes; evaluation episodes 1000..1003):")
print("idling helps / idling costs, summed over the 10 fleets of each module")
for r in ["warehouse8-lowload", "warehouse8-mixed"]:
    counts = {}
    for s in range(1000, 1010):
        report = json.load(open(os.path.join(out, f"{r}-{s}.json")))
        for f in report["fleets"]:
            c = counts.setdefault(f["name"], [0, 0, 0.0])
            for robot in f["robots"]:
                v = robot.get("idle_value")
                if v is not None:
                    c[0 if v >= 0 else 1] += 1
            c[2] += f["return"] / 10
    print(f"{r}:")
    for name, (helps, costs, ret) in counts.items():
        print(f"  {name:>10}: {helps:3d} help, {costs:3d} cost, mean return {ret:7.2f}")
PY
