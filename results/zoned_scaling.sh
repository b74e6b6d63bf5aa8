#!/usr/bin/env bash
# The zoned warehouses against warehouse8 under the scripted heuristic: orders per robot per
# episode, metres driven per delivery, blocked time, and the cost (CPU seconds per simulated
# robot-second, peak memory). One evaluation episode per size (seed 1000) and the detector's
# knockout episodes (one per robot) with it: CPU per robot-second counts all of them. Run from
# the repository root; FLEETCREDIT names the binary (default target/release/fleetcredit).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
echo "scenario robots orders_per_robot metres_per_delivery blocked_pct cpu_s us_per_robot_s max_rss_mb"
for s in warehouse8 warehouse64 warehouse128 warehouse256; do
  /usr/bin/time -f "%U %S %M" -o "$DIR/time" "$B" --scenario "$s" --policy heuristic \
    --eval-seed 1000 --eval-episodes 1 --set 'references=[]' --json "$DIR/$s.json" > /dev/null
  python3 - "$DIR/$s.json" "$DIR/time" "$s" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
user, system, rss = open(sys.argv[2]).read().split()[-3:]
fleet = report["fleets"][0]
robots = fleet["robots"]
n = len(robots)
deliveries = sum(r["deliveries"] for r in robots)
metres = sum(r["metres"] for r in robots)
blocked = sum(r["blocked_fraction"] for r in robots) / n
cpu = float(user) + float(system)
episode_s = 300.0
# The evaluation episode and one knockout episode per robot (n - 1 robots working in each).
robot_seconds = episode_s * (n + n * (n - 1))
print(f"{sys.argv[3]} {n} {deliveries / n:.2f} {metres / max(deliveries, 1e-9):.1f} "
      f"{100 * blocked:.1f} {cpu:.1f} {1e6 * cpu / robot_seconds:.2f} {int(rss) / 1024:.0f}")
PY
done
