"""COMA against shared-td on the zoned team-size study's CSVs: one-sided exact permutation tests
(COMA fewer freeloaders, more orders per hour), Holm-Bonferroni adjusted over the four
comparisons. Run from the repository root: python3 results/team_size_versus.py"""

import csv
import itertools

def column(path, module, field):
    return [float(r[field]) for r in csv.DictReader(open(path)) if r["module"] == module]

def p_greater(a, b):
    """Exact one-sided permutation p-value that mean(a) > mean(b)."""
    pooled, n = a + b, len(a)
    observed = sum(a) / n - sum(b) / len(b)
    total = sum(pooled)
    hits = count = 0
    for chosen in itertools.combinations(range(len(pooled)), n):
        s = sum(pooled[k] for k in chosen)
        diff = s / n - (total - s) / len(b)
        hits += diff >= observed - 1e-12
        count += 1
    return hits / count

tests = []
for size in (8, 64):
    path = f"results/team_size_zoned/scaling_warehouse{size}.csv"
    coma_f, td_f = column(path, "coma", "freeloaders"), column(path, "shared-td", "freeloaders")
    coma_o, td_o = column(path, "coma", "orders_per_hour"), column(path, "shared-td", "orders_per_hour")
    tests.append((f"warehouse{size}: coma fewer freeloaders than shared-td", p_greater(td_f, coma_f)))
    tests.append((f"warehouse{size}: coma more orders/hour than shared-td", p_greater(coma_o, td_o)))
order = sorted(range(len(tests)), key=lambda k: tests[k][1])
adjusted, running = [0.0] * len(tests), 0.0
for rank, k in enumerate(order):
    running = max(running, min(1.0, (len(tests) - rank) * tests[k][1]))
    adjusted[k] = running
for (name, p), q in zip(tests, adjusted):
    print(f"{name}: p = {p:.2g}, Holm-adjusted {q:.2g}")
