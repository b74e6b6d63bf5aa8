#!/usr/bin/env bash
# Start-up of large fleets: layouts generated in warehouse32's pattern (block columns of ten
# racks and a 3-cell aisle, block rows P R R P with cross-aisles, pads down the left wall, drop
# points down the right, starts at the bottom) for 64 to 512 robots, each run as a heuristic
# fleet for one simulated second (so the time is the scenario's load: the layout's checks and
# the navigation tables). These layouts only measure start-up; their trips are longer than
# warehouse8's, so they are not a team-size series. Prints robots, walkable cells, wall seconds
# and peak memory. FLEETCREDIT names the binary (default target/release/fleetcredit).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
python3 - "$DIR" <<'PY'
import math, re, sys
d = sys.argv[1]
base = open("scenarios/warehouse32.toml").read()
for robots, bx, by in [(64, 6, 5), (128, 8, 8), (256, 11, 11), (512, 16, 15)]:
    width = 3 + bx * 13 + 1
    rows = ["#" * width, "#" + "." * (width - 2) + "#"]
    for j in range(by):
        for k, kind in enumerate("PRRP"):
            line = ["#", ".", "C" if k in (1, 2) else "."]
            for b in range(bx):
                line += [kind] * 10 + ["."] * 3
            line = line[: width - 1]
            line[-1] = "D" if k in (1, 2) else "."
            line.append("=" if k in (1, 2) else "#")
            rows.append("".join(line))
        rows.append("#" + "." * (width - 2) + "#")
    starts = math.ceil(robots / (width - 4))
    for s in range(starts + 1):
        rows.append("#." + ("S" * (width - 4) if s < starts else "." * (width - 4)) + ".#")
    rows.append("#" * width)
    open(f"{d}/w{robots}.txt", "w").write("\n".join(rows) + "\n")
    toml = re.sub(r'layout = ".*"', f'layout = "w{robots}.txt"', base)
    toml = re.sub(r"(?m)^count = \d+", f"count = {robots}", toml)
    open(f"{d}/w{robots}.toml", "w").write(toml)
    walkable = sum(ch not in "#R=" for r in rows for ch in r)
    open(f"{d}/w{robots}.cells", "w").write(str(walkable))
PY
echo "robots walkable_cells wall_s max_rss_kb"
for r in 64 128 256 512; do
  /usr/bin/time -f "%e %M" -o "$DIR/time" "$B" --scenario "$DIR/w$r.toml" --policy heuristic \
    --eval-episodes 1 --set episode_s=1 --set 'references=[]' > /dev/null
  echo "$r $(cat "$DIR/w$r.cells") $(tail -1 "$DIR/time")"
done
