#!/usr/bin/env bash
# The README's learning tables: every setting frozen, the final seeds used once. Training
# seeds 2000..2019, evaluation episodes 2000..2015 (16 per fleet). Run from the repository root
# (FLEETCREDIT names the binary; by default target/release/fleetcredit). Each invocation
# appends its wall time to sweep_time_REGIME.txt, a line each.
set -euo pipefail
B=${FLEETCREDIT:-target/release/fleetcredit}
for r in "$@"; do
  /usr/bin/time -q -a -f "%e s" -o results/sweep_time_$r.txt \
    $B sweep --scenario $r --credit shared,shared-td,coma,difference --budgets 40,80 \
      --seeds 2000..2020 --eval-seed 2000 --eval-episodes 16 --csv results/sweep_$r.csv \
      --summary results/sweep_${r}_summary.csv --svg results/sweep_$r.svg > results/sweep_$r.txt
done
