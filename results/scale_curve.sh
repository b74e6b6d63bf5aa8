#!/usr/bin/env bash
# The cost against team size on the zoned warehouses (warehouse8 is their zone): start-up (a
# heuristic fleet run for one simulated second: the layout's checks and the navigation tables)
# with its peak memory, then `bench`'s heuristic rollouts on one thread (16 episodes a
# measurement, median of 3) as CPU microseconds per simulated robot-second. Run from the
# repository root; FLEETCREDIT names the binary (default target/release/fleetcredit).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
SIZES=${SIZES:-warehouse8 warehouse64 warehouse128 warehouse256 warehouse512 warehouse1024}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
echo "scenario robots startup_s startup_rss_mb sim_s_per_wall_s_1_thread us_per_robot_s"
for s in $SIZES; do
  /usr/bin/time -f "%e %M" -o "$DIR/load" "$B" --scenario "$s" --policy heuristic --eval-episodes 1 \
    --set episode_s=1 --set 'detector.rule="idle"' --set 'references=[]' > /dev/null
  "$B" bench --scenario "$s" --credit shared --budgets 1 --repeats 3 --json "$DIR/$s.json" > /dev/null
  python3 - "$DIR/$s.json" "$DIR/load" "$s" <<'PY'
import json, re, sys
bench = json.load(open(sys.argv[1]))
wall, rss = open(sys.argv[2]).read().split()[-2:]
robots = int(re.search(r"\d+$", sys.argv[3]).group())
rate = bench["realtime_factor_1t"]
print(f"{sys.argv[3]} {robots} {float(wall):.2f} {int(rss) / 1024:.0f} {rate:.0f} {1e6 / (rate * robots):.2f}")
PY
done
