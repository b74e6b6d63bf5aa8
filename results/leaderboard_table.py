"""The leaderboard's markdown table rows for one budget, from a sweep's summary CSV (the
`--summary` of results/leaderboard.sh): freeloaders, seeds with any, robots idle more than 30%
of the time, orders/hour and return, each a mean over the training seeds with its 95%
interval. Run from the repository root:
python3 results/leaderboard_table.py results/leaderboard_warehouse8-mixed_summary.csv 320 [--label]
(--label names each row `module`, N episodes, as the tables of two budgets do)."""

import csv
import sys


def number(x, digits):
    return f"{float(x):,.{digits}f}"


def rows(path, budget, label):
    out = []
    for r in csv.DictReader(open(path)):
        if r["episodes"] != str(budget):
            continue
        name = f"`{r['module']}`" + (f", {budget} episodes" if label else "")
        free = f"{number(r['freeloaders'], 2)} [{number(r['freeloaders_low'], 2)}, {number(r['freeloaders_high'], 2)}]"
        anyf = (f"{r['seeds_with_freeloaders']}/{r['seeds']} "
                f"[{number(r['with_freeloaders_low'], 2)}, {number(r['with_freeloaders_high'], 2)}]")
        idle = number(r["idle_above_0_3"], 2)
        orders = f"{number(r['orders_per_hour'], 0)} [{number(r['orders_low'], 0)}, {number(r['orders_high'], 0)}]"
        ret = f"{number(r['return'], 2)} [{number(r['return_low'], 2)}, {number(r['return_high'], 2)}]"
        out.append(f"| {name} | {free} | {anyf} | {idle} | {orders} | {ret} |")
    return out


if __name__ == "__main__":
    print("\n".join(rows(sys.argv[1], int(sys.argv[2]), "--label" in sys.argv[3:])))
