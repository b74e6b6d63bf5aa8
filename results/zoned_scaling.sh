#!/usr/bin/env bash
# The zoned warehouses against warehouse8 under the scripted heuristic: orders per robot per
# episode, metres driven per delivery, blocked time, and the cost (CPU seconds per simulated
# robot-second, peak memory). One evaluation episode per size (seed 1000) with the detector's
# knockout and forced-work episodes (every robot knocked out on warehouse8, the idle robots
# only on the zoned ones: their experiments say `knockouts = "candidates"`, and from
# warehouse128 up `scope = "zone"`, a knocked-out robot's episodes its zone's alone, with one
# more episode per zone measured); CPU per robot-second counts every episode run, a zone's
# episode at its zone's robots (it still passes over the whole fleet's list each tick, so
# those rows are not comparable with the whole-world ones). Run from the repository root;
# FLEETCREDIT names the binary (default target/release/fleetcredit), SIZES the scenarios;
# experiments/NAME.toml is read for `scope` without following its `extends`.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
SIZES=${SIZES:-warehouse8 warehouse16-zoned warehouse32-zoned warehouse64 warehouse128 warehouse256 warehouse512 warehouse1024 warehouse8-mixed warehouse32-mixed}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
echo "scenario robots orders_per_robot metres_per_delivery blocked_pct episodes cpu_s us_per_robot_s max_rss_mb"
for s in $SIZES; do
  /usr/bin/time -f "%U %S %M" -o "$DIR/time" "$B" --scenario "$s" --policy heuristic \
    --eval-seed 1000 --eval-episodes 1 --set 'references=[]' --json "$DIR/$s.json" > /dev/null
  python3 - "$DIR/$s.json" "$DIR/time" "$s" <<'PY'
import json, sys, tomllib
report = json.load(open(sys.argv[1]))
def toml(path):
    try:
        return tomllib.load(open(path, "rb"))
    except FileNotFoundError:
        return {}
world = toml(f"scenarios/{sys.argv[3]}.toml").get("zones", {})
zones = world.get("columns", 1) * world.get("rows", 1)
by_zone = toml(f"experiments/{sys.argv[3]}.toml").get("detector", {}).get("scope") == "zone"

user, system, rss = open(sys.argv[2]).read().split()[-3:]
fleet = report["fleets"][0]
robots = fleet["robots"]
n = len(robots)
deliveries = sum(r["deliveries"] for r in robots)
metres = sum(r["metres"] for r in robots)
blocked = sum(r["blocked_fraction"] for r in robots) / n
knocked = sum(r.get("knockout_marginal") is not None for r in robots)
worked = sum(r.get("idle_value") is not None for r in robots)
cpu = float(user) + float(system)
episode_s = 300.0
# The evaluation episode, a knockout episode per knocked-out robot (n - 1 robots working)
# and a forced-work episode per idle robot (n robots); zone-scoped, those of the zone's
# robots, and one episode as is of each zone with a robot knocked out (robot r's zone is
# r // (n / zones) on these maps: each zone's starts are numbered together).
team = n // zones if by_zone and zones > 1 else n
homes = {k // team for k, r in enumerate(robots) if r.get("knockout_marginal") is not None}
baselines = len(homes) if by_zone and zones > 1 else 0
robot_seconds = episode_s * (n + knocked * (team - 1) + worked * team + baselines * team)
print(f"{sys.argv[3]} {n} {deliveries / n:.2f} {metres / max(deliveries, 1e-9):.1f} "
      f"{100 * blocked:.1f} {1 + knocked + worked + baselines} {cpu:.1f} "
      f"{1e6 * cpu / robot_seconds:.2f} {int(rss) / 1024:.0f}")
PY
done
