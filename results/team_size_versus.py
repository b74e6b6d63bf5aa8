"""COMA and the difference reward against shared-td, the difference reward against shared,
COMA with the zone critic (`coma-zones`, coma_zones/) against COMA (pymarl's critic) and
shared-td, COMA with the zone critic of the zone's own reward (`coma-local`, coma_local/)
against COMA, the zone critic, shared-td, shared and shared-td with the zone's own reward
(`shared-td-local`, shared_local/, which is also tested against shared-td), both at 256
robots with 512 critic steps (`coma-local-512`, `shared-td-local-512`, local_steps512/) against
each other and their 16-step runs, and COMA against
VDN, IPPO and Shapley-Q (baselines/), on the zoned team-size
study's CSVs: one-sided exact permutation tests
(fewer freeloaders, more orders per hour) at every size where both modules ran,
Holm-Bonferroni adjusted over all the comparisons. Run from the repository root:
python3 results/team_size_versus.py > results/team_size_zoned/versus.txt"""

import csv
import itertools
import os

SCENARIOS = ["warehouse8", "warehouse16-zoned", "warehouse32-zoned", "warehouse64", "warehouse128",
             "warehouse256"]

def column(path, module, field):
    if not os.path.exists(path):
        return []
    module = {"coma-zones": "coma", "coma-local": "coma", "shared-td-local": "shared-td",
              "coma-local-512": "coma", "shared-td-local-512": "shared-td"}.get(module, module)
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

def runs(scenario, module):
    """The study's CSV of `module` on `scenario`: the difference reward's branches are
    zone-scoped and the critics of coma-zones, coma-local and shared-td-local read one zone,
    so their runs are studies of their own (difference_zone/, coma_zones/, coma_local/,
    shared_local/, and with 512 critic steps local_steps512/); VDN, IPPO and Shapley-Q ran later, beside `shared`'s runs again
    (baselines/)."""
    own = {"difference": "/difference_zone", "coma-zones": "/coma_zones",
           "coma-local": "/coma_local", "shared-td-local": "/shared_local",
           "coma-local-512": "/local_steps512", "shared-td-local-512": "/local_steps512",
           "vdn": "/baselines",
           "ippo": "/baselines", "shapley-q": "/baselines"}
    return f"results/team_size_zoned{own.get(module, '')}/scaling_{scenario}.csv"

def print_holm(tests):
    """Each (name, p) of `tests` with its Holm-Bonferroni adjusted p over all of them."""
    order = sorted(range(len(tests)), key=lambda k: tests[k][1])
    adjusted, running = [0.0] * len(tests), 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (len(tests) - rank) * tests[k][1]))
        adjusted[k] = running
    for (name, p), q in zip(tests, adjusted):
        print(f"{name}: p = {p:.2g}, Holm-adjusted {q:.2g}")

if __name__ == "__main__":
    tests = []
    for better, worse in (("coma", "shared-td"), ("difference", "shared-td"), ("difference", "shared"),
                          ("coma-zones", "coma"), ("coma-zones", "shared-td"), ("coma", "vdn"),
                          ("coma", "ippo"), ("coma", "shapley-q"), ("coma-local", "coma"),
                          ("coma-local", "coma-zones"), ("coma-local", "shared-td"),
                          ("coma-local", "shared"), ("coma-local", "shared-td-local"),
                          ("shared-td-local", "shared-td"), ("coma-local-512", "shared-td-local-512"),
                          ("coma-local-512", "coma-local"),
                          ("shared-td-local-512", "shared-td-local")):
        for scenario in SCENARIOS:
            b_f, w_f = column(runs(scenario, better), better, "freeloaders"), column(runs(scenario, worse), worse, "freeloaders")
            b_o, w_o = column(runs(scenario, better), better, "orders_per_hour"), column(runs(scenario, worse), worse, "orders_per_hour")
            if not (b_f and w_f):
                continue
            tests.append((f"{scenario}: {better} fewer freeloaders than {worse}", p_greater(w_f, b_f)))
            tests.append((f"{scenario}: {better} more orders/hour than {worse}", p_greater(b_o, w_o)))
    print_holm(tests)
