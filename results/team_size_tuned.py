"""The zoned team-size study at each method's own settings tuned on warehouse8
(results/team_size_zoned/tuned/, and tuned_large/ at 128 and 256 robots where it ran): COMA
against shared-td and every other baseline, shared-td against shared, and COMA and shared-td
tuned against their own runs at the experiment's settings (the main study's CSVs). One-sided
exact permutation tests (fewer freeloaders, more orders per hour) at every size where every
module of PAIRS ran all ten seeds (4000..4009; a size in progress is left out),
Holm-Bonferroni adjusted over all of them. Run from the repository root:
python3 results/team_size_tuned.py > results/team_size_zoned/tuned/versus.txt"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from team_size_versus import SCENARIOS, column, p_greater, print_holm  # noqa: E402


def runs(scenario, module):
    """The CSV of `module` on `scenario`: a tuned run (`coma`, `shared-td`, ...) from tuned/
    (tuned_large/ from 128 robots), a run at the experiment's settings (`coma@experiment`)
    from the main study."""
    if module.endswith("@experiment"):
        return f"results/team_size_zoned/scaling_{scenario}.csv"
    large = scenario in ("warehouse128", "warehouse256")
    return f"results/team_size_zoned/{'tuned_large' if large else 'tuned'}/scaling_{scenario}.csv"


SEEDS = 10

PAIRS = [("coma", "shared-td"), ("coma", "mappo"), ("coma", "ippo"), ("coma", "vdn"),
         ("coma", "qmix"), ("coma", "shapley-q"), ("shared-td", "shared"),
         ("coma", "coma@experiment"), ("shared-td", "shared-td@experiment")]


def of(scenario, module, field):
    """`field` of `module`'s runs on `scenario` (`coma@experiment`: COMA's in the main study)."""
    return column(runs(scenario, module), module.split("@")[0], field)


if __name__ == "__main__":
    tests = []
    modules = {m for pair in PAIRS for m in pair}
    complete = [s for s in SCENARIOS
                if all(len(of(s, m, "freeloaders")) == SEEDS for m in modules)]
    for better, worse in PAIRS:
        for scenario in complete:
            b_f, w_f = of(scenario, better, "freeloaders"), of(scenario, worse, "freeloaders")
            b_o, w_o = of(scenario, better, "orders_per_hour"), of(scenario, worse, "orders_per_hour")
            tests.append((f"{scenario}: {better} fewer freeloaders than {worse}", p_greater(w_f, b_f)))
            tests.append((f"{scenario}: {better} more orders/hour than {worse}", p_greater(b_o, w_o)))
    print_holm(tests)
