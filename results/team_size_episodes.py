"""Episodes to a good fleet against team size, from the budget-grid team-size study
(results/team_size_zoned/episodes/, made by `results/team_size_zoned.sh` with EPISODES=1).

A seed's value is its first budget of the grid whose fleet has no freeloaders and at least
95% of the heuristic's orders/hour, beyond the grid where it has none. Two kinds of one-sided test, Holm-Bonferroni adjusted
together over the whole family:
- at each size, that module A reaches a good fleet sooner than module B: a permutation test
  of the rank sum (mid-ranks; seeds beyond the grid tie above every budget), exact for up to
  2 million splits (10 seeds a module: 184,756);
- for each module, that its episodes to a good fleet grow with the team: Kendall's S
  (concordant minus discordant pairs) between the fleet size and the seed's value, its
  p-value from 10,000 permutations of the values over the sizes (a fixed random seed, so the
  output is the same on every run).
The heuristic's figure is the printout's unrounded one; the script recomputes every cell of
the study's printed table and stops if one differs. Run from the repository root:
python3 results/team_size_episodes.py > results/team_size_zoned/episodes/tests.txt
(a study's folder may be given as the first argument)."""

import csv
import itertools
import math
import random
import re
import sys

DIR = sys.argv[1] if len(sys.argv) > 1 else "results/team_size_zoned/episodes"
SHARE = 0.95
BEYOND = float("inf")


def study():
    """The study's printout: [(scenario, robots, heuristic orders/hour)] in its order, the
    budget grid, and the table's cells {(module, robots): text}."""
    sizes, budgets, cells, header = [], set(), {}, None
    lines = open(f"{DIR}/team_size.txt").read().splitlines()
    for k, line in enumerate(lines):
        m = re.match(r"(\S+): (\d+) robots, heuristic [\d.]+ orders/hour per robot$", line)
        if m:
            good = re.match(r"  a good fleet: .* heuristic's ([\d.e+-]+) orders/hour$",
                            lines[k + 1] if k + 1 < len(lines) else "")
            if not good:
                sys.exit(f"{DIR}/team_size.txt: no good-fleet line after {line!r} "
                         "(is it a study on a budget grid?)")
            sizes.append((m.group(1), int(m.group(2)), float(good.group(1))))
        b = re.match(r"\s*\S+ at\s+(\d+) episodes: freeloaders", line)
        if b:
            budgets.add(int(b.group(1)))
        if line[:10].strip() == "module" and "robots" in line:
            # Each column ends where its header does (cells are right-aligned under it).
            found = list(re.finditer(r"(\d+) robots", line))
            header = [int(m.group(1)) for m in found]
            spans = list(zip([10] + [m.end() for m in found[:-1]], [m.end() for m in found]))
        elif header:
            row = [line[a:b].strip() for a, b in spans]
            if not all(re.match(r"(\d+/\d+ |-$)", c) for c in row):
                header = None  # the table has ended
                continue
            for robots, c in zip(header, row):
                if c != "-":
                    cells[(line[:10].strip(), robots)] = c
    if not sizes or not cells:
        sys.exit(f"{DIR}/team_size.txt holds no finished budget-grid study")
    robots = [r for _, r, _ in sizes]
    if len(set(robots)) != len(robots):
        sys.exit("two scenarios of one fleet size: the table cannot tell them apart")
    return sizes, sorted(budgets), cells


def first_good(scenario, heuristic, grid, modules):
    """{module: [each seed's first good budget, or BEYOND]}, seeds in order: the CSV's whole
    rows of the grid's budgets and the table's modules (as the study reads them)."""
    runs = {}
    for r in csv.DictReader(open(f"{DIR}/scaling_{scenario}.csv")):
        if None in r.values() or r["module"] not in modules or int(r["episodes"]) not in grid:
            continue
        good = int(r["freeloaders"]) == 0 and float(r["orders_per_hour"]) >= SHARE * heuristic
        seeds = runs.setdefault(r["module"], {})
        best = seeds.setdefault(int(r["seed"]), BEYOND)
        if good:
            seeds[int(r["seed"])] = min(best, int(r["episodes"]))
    return {m: [v for _, v in sorted(s.items())] for m, s in runs.items()}


def cell(vs):
    """The study's table cell for these seeds' values (src/cli/warehouse.rs)."""
    xs, n = sorted(vs), len(vs)
    middle = [xs[n // 2]] if n % 2 else xs[n // 2 - 1:n // 2 + 1]
    median = sum(middle) / len(middle)
    text = f"{sum(v != BEYOND for v in vs)}/{n} "
    if median == BEYOND or median != int(median):
        text += show(median) if median == BEYOND else f"{median:.1f}"
    else:
        text += str(int(median))
    below, term, k = 0.0, 0.5 ** n, None
    for j in range(1, n // 2 + 1):
        below += term
        if below > 0.025:
            break
        k, term = j, term * (n - j + 1) / j
    if k:
        text += f" [{show(xs[k - 1])}, {show(xs[n - k])}]"
    return text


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


def p_sooner(a, b, rng):
    """One-sided permutation p-value that a's values are smaller than b's (rank sum): exact
    where the splits number at most 2 million, else from 20,000 random splits."""
    ranks = midranks(a + b)
    observed = sum(ranks[: len(a)])
    if math.comb(len(ranks), len(a)) <= 2_000_000:
        hits = count = 0
        for chosen in itertools.combinations(range(len(ranks)), len(a)):
            hits += sum(ranks[k] for k in chosen) <= observed + 1e-9
            count += 1
        return hits / count
    hits = sum(sum(rng.sample(ranks, len(a))) <= observed + 1e-9 for _ in range(20000))
    return (hits + 1) / 20001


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


sizes, grid, printed = study()
GRID_MAX = max(grid)
modules = list(dict.fromkeys(m for m, _ in printed))  # the table's order
values = {}  # (module, robots) -> per-seed values
for scenario, robots, heuristic in sizes:
    for module, vs in first_good(scenario, heuristic, grid, modules).items():
        values[(module, robots)] = vs
for (module, robots), vs in values.items():
    if printed.get((module, robots)) != cell(vs):
        sys.exit(f"{module} at {robots} robots: {cell(vs)!r} here, "
                 f"{printed.get((module, robots))!r} in the study's table")
robots_list = [r for _, r, _ in sizes]
print(f"each seed's first budget with a good fleet, of {', '.join(map(str, grid))} (sorted):")
for m in modules:
    for r in robots_list:
        if (m, r) in values:
            print(f"  {m:>10} at {r:>3} robots: {' '.join(show(v) for v in sorted(values[(m, r)]))}")

rng = random.Random(4000)
tests = []
for sooner, later in (("coma", "shared-td"), ("coma", "shared"), ("shared-td", "shared"),
                      ("coma", "mappo")):
    for r in robots_list:
        a, b = values.get((sooner, r)), values.get((later, r))
        if a and b:
            tests.append((f"{r} robots: {sooner} reaches a good fleet sooner than {later}",
                          p_sooner(a, b, rng)))
for m in modules:
    xs = [r for r in robots_list for _ in values.get((m, r), [])]
    ys = [v for r in robots_list for v in values.get((m, r), [])]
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
