#!/usr/bin/env bash
# The detector's knockout and forced-work episodes in the robot's zone alone against the whole
# world: one warehouse128 main job (shared, 20 training episodes, training seed 5, 2 evaluation
# episodes, the experiment's candidate knockouts) with `detector.scope` "fleet" and "zone";
# wall and CPU time of each job, and per fleet how far the two scopes' knockout marginals and
# idling values are apart and whether they flag the same freeloaders. Run from the repository
# root; FLEETCREDIT names the binary (default target/release/fleetcredit).
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
for scope in fleet zone; do
  /usr/bin/time -f "scope $scope: %e s wall, %U s user" -o "$DIR/$scope.time" \
    "$B" train --scenario warehouse128 --credit shared --budgets 20 --seeds 5 --eval-episodes 2 \
      --set "detector.scope=\"$scope\"" --json "$DIR/$scope.json" > /dev/null 2>&1
  cat "$DIR/$scope.time"
done
python3 - "$DIR/fleet.json" "$DIR/zone.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
print("fleet freeloaders(fleet scope) freeloaders(zone scope) same measured within_1e-4 max|diff| mean|diff| mean|value|")
for fa, fb in zip(a["fleets"], b["fleets"]):
    pairs = [(x[k], y[k]) for k in ("knockout_marginal", "idle_value")
             for x, y in zip(fa["robots"], fb["robots"]) if x.get(k) is not None]
    diff = [abs(x - y) for x, y in pairs]
    size = [abs(x) for x, _ in pairs]
    close = sum(d <= 1e-4 for d in diff)
    stats = (f"{len(pairs)} {close} {max(diff):.4f} {sum(diff) / len(diff):.4f} "
             f"{sum(size) / len(size):.3f}" if pairs else "0 - - - -")
    print(fa["name"], len(fa["freeloaders"]), len(fb["freeloaders"]),
          fa["freeloaders"] == fb["freeloaders"], stats)
PY
