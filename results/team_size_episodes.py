"""Episodes to a good fleet against team size, from the budget-grid team-size study
(results/team_size_zoned/episodes/, made by `results/team_size_zoned.sh` with EPISODES=1).

A seed's value is its first budget of the grid whose fleet has no freeloaders and at least
95% of the heuristic's orders/hour (the heuristic's figure read from the study's printout),
beyond the grid where it has none. Two kinds of one-sided test, Holm-Bonferroni adjusted
together over the whole family:
- at each size, that module A reaches a good fleet sooner than module B: an exact
  permutation test of the rank sum (mid-ranks; seeds beyond the grid tie above every budget);
- for each module, that its episodes to a good fleet grow with the team: Kendall's tau
  between the fleet size and the seed's value, its p-value from 10,000 permutations of the
  values over the sizes (a fixed random seed, so the output is the same on every run).
The script checks its seeds reaching a good fleet against the study's printed table and stops
if they differ. Run from the repository root:
python3 results/team_size_episodes.py > results/team_size_zoned/episodes/tests.txt
(a study's folder may be given as the first argument)."""

import csv
import itertools
import random
import re
import sys

DIR = sys.argv[1] if len(sys.argv) > 1 else "results/team_size_zoned/episodes"
SHARE = 0.95
BEYOND = float("inf")


def study():
    """{scenario: (robots, heuristic orders/hour)} in the printout's order, and the table's
    reached counts {(module, robots): 'k/n'}."""
    sizes, reached, header = {}, {}, None
    for line in open(f"{DIR}/team_size.txt"):
        m = re.match(r"(\S+): (\d+) robots, heuristic ([\d.]+) orders/hour per robot", line)
        if m:
            robots = int(m.group(2))
            sizes[m.group(1)] = (robots, float(m.group(3)) * robots)
        if line.split()[:1] == ["module"] and "robots" in line:
            header = [int(x) for x in re.findall(r"(\d+) robots", line)]
        elif header and re.match(r"\s*\S+\s+\d+/\d+", line):
            module, *cells = line.split()
            counts = [c for c in cells if "/" in c]
            for robots, c in zip(header, counts):
                reached[(module, robots)] = c
    return sizes, reached


def first_good(scenario, heuristic):
    """{module: [each seed's first good budget, or BEYOND]}, seeds in order."""
    runs = {}
    for r in csv.DictReader(open(f"{DIR}/scaling_{scenario}.csv")):
        good = int(r["freeloaders"]) == 0 and float(r["orders_per_hour"]) >= SHARE * heuristic
        seeds = runs.setdefault(r["module"], {})
        best = seeds.setdefault(int(r["seed"]), BEYOND)
        if good:
            seeds[int(r["seed"])] = min(best, int(r["episodes"]))
    return {m: [v for _, v in sorted(s.items())] for m, s in runs.items()}


def midranks(values):
    order = sorted(range(len(values)), key=lambda k: values[k])
    ranks = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def p_sooner(a, b):
    """Exact one-sided permutation p-value that a's values are smaller than b's (rank sum)."""
    ranks = midranks(a + b)
    observed = sum(ranks[: len(a)])
    hits = count = 0
    for chosen in itertools.combinations(range(len(ranks)), len(a)):
        hits += sum(ranks[k] for k in chosen) <= observed + 1e-9
        count += 1
    return hits / count


def sign(a, b):
    return (a > b) - (a < b)


def kendall(xs, ys):
    """Kendall's S: concordant minus discordant pairs (ties count neither)."""
    n = len(xs)
    return sum(sign(xs[j], xs[i]) * sign(ys[j], ys[i]) for i in range(n) for j in range(i + 1, n))


def p_grows(xs, ys, rng, permutations=10000):
    observed = kendall(xs, ys)
    ys = list(ys)
    hits = 0
    for _ in range(permutations):
        rng.shuffle(ys)
        hits += kendall(xs, ys) >= observed
    return (hits + 1) / (permutations + 1), observed


def show(v):
    return ">" + str(GRID_MAX) if v == BEYOND else str(v)


sizes, printed = study()
values = {}  # (module, robots) -> per-seed values
GRID_MAX = 0
for scenario, (robots, heuristic) in sizes.items():
    for module, vs in first_good(scenario, heuristic).items():
        values[(module, robots)] = vs
for r in csv.DictReader(open(f"{DIR}/scaling_{next(iter(sizes))}.csv")):
    GRID_MAX = max(GRID_MAX, int(r["episodes"]))
for (module, robots), vs in values.items():
    mine = f"{sum(v != BEYOND for v in vs)}/{len(vs)}"
    if printed.get((module, robots)) != mine:
        sys.exit(f"{module} at {robots} robots: {mine} seeds reach a good fleet here, "
                 f"{printed.get((module, robots))} in the study's table")

modules = list(dict.fromkeys(m for m, _ in printed))  # the table's order
robots_list = [r for r, _ in sizes.values()]
print("each seed's first budget with a good fleet (sorted):")
for m in modules:
    for r in robots_list:
        print(f"  {m:>10} at {r:>3} robots: {' '.join(show(v) for v in sorted(values[(m, r)]))}")

tests = []
for sooner, later in (("coma", "shared-td"), ("coma", "shared"), ("shared-td", "shared"),
                      ("coma", "mappo")):
    for r in robots_list:
        a, b = values.get((sooner, r)), values.get((later, r))
        if a and b:
            tests.append((f"{r} robots: {sooner} reaches a good fleet sooner than {later}",
                          p_sooner(a, b)))
rng = random.Random(4000)
for m in modules:
    xs = [r for r in robots_list for _ in values[(m, r)]]
    ys = [v for r in robots_list for v in values[(m, r)]]
    p, s = p_grows(xs, ys, rng)
    tests.append((f"{m}: episodes to a good fleet grow with the team (Kendall S = {s})", p))
order = sorted(range(len(tests)), key=lambda k: tests[k][1])
adjusted, running = [0.0] * len(tests), 0.0
for rank, k in enumerate(order):
    running = max(running, min(1.0, (len(tests) - rank) * tests[k][1]))
    adjusted[k] = running
print(f"one-sided tests, Holm-adjusted over all {len(tests)}:")
for (name, p), q in zip(tests, adjusted):
    print(f"  {name}: p = {p:.2g}, Holm-adjusted {q:.2g}")
