"""COMA's zone-local critic against shared-td told the same (zones-local), at 512 robots with
1,024 critic steps (local_512robots/) and at 1,024 robots with 2,048 (local_1024robots/): the
same one-sided exact permutation tests as team_size_versus.py (fewer freeloaders, more orders
per hour), Holm-Bonferroni adjusted over these tests alone (a family of their own beside
versus.txt's). Run from the repository root:
python3 results/team_size_large.py > results/team_size_zoned/large.txt"""

import os

from team_size_versus import column, p_greater, print_holm

tests = []
for scenario, folder in (("warehouse512", "local_512robots"), ("warehouse1024", "local_1024robots")):
    path = f"results/team_size_zoned/{folder}/scaling_{scenario}.csv"
    if not os.path.exists(path):
        continue
    coma_f, td_f = column(path, "coma", "freeloaders"), column(path, "shared-td", "freeloaders")
    coma_o, td_o = column(path, "coma", "orders_per_hour"), column(path, "shared-td", "orders_per_hour")
    if not (coma_f and td_f):
        continue
    print(f"{scenario}: {len(coma_f)} seeds of coma, {len(td_f)} of shared-td")
    tests.append((f"{scenario}: coma-local fewer freeloaders than shared-td-local", p_greater(td_f, coma_f)))
    tests.append((f"{scenario}: coma-local more orders/hour than shared-td-local", p_greater(coma_o, td_o)))
print_holm(tests)
