"""The budget sweep on a Ray cluster: ``python -m fleetcredit.sweep --address HOST:PORT ...``.

A sweep is a list of independent runs (module, budget, training seed; the same evaluation
seeds for all), in the order the Rust ``fleetcredit sweep`` runs them. Each run is a Ray
task calling the same Rust function the Rust sweep calls, so its row is the same; a run is a
pure function of its inputs, so a task Ray retries after a lost worker gives the same row
again. Rows are appended to the CSV in the sweep's order as they become available, each as
one synced write; runs already in the CSV are skipped, so a stopped sweep resumes where it
stopped. The CSV is the Rust sweep's, row for row (``train_seconds`` aside, a wall time).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from . import _core

DESCRIPTION = (
    "Run fleetcredit's budget sweep as Ray tasks, one task per (module, budget, training "
    "seed), and write the CSV the Rust `fleetcredit sweep --csv` writes, row for row. "
    "Rerun with the same CSV to resume. It takes the Rust sweep's experiment flags "
    "(--experiment, --credit, --budgets, --seeds, --eval-seed, --set KEY=VALUE) with the same "
    "meaning. The figures and the summary come from `fleetcredit sweep` on the finished CSV."
)


def seeds_text(text: str) -> str:
    """Training seeds in the grammar of the Rust CLI's --seeds (N: seed N alone, A..B with B
    excluded, A..=B), checked by the Rust parser; kept as text for the Rust side."""
    try:
        _core.parse_seeds(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def whole(lo: int, hi: int):
    """A whole number in [lo, hi], for argparse."""

    def parse(text: str) -> int:
        try:
            n = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
        if not lo <= n <= hi:
            raise argparse.ArgumentTypeError(f"{n} is outside [{lo}, {hi}]")
        return n

    return parse


def parse_list(kind):
    def parse(text: str):
        try:
            items = [kind(x) for x in text.split(",") if x.strip()]
        except (ValueError, argparse.ArgumentTypeError) as e:
            raise argparse.ArgumentTypeError(f"'{text}': {e}") from None
        if not items:
            raise argparse.ArgumentTypeError("name at least one")
        return items

    return parse


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m fleetcredit.sweep", description=DESCRIPTION)
    p.add_argument(
        "--address",
        default=None,
        help="the Ray cluster's head, HOST:PORT (as `ray start --head --port PORT` prints), "
        "or 'auto' for the cluster this machine belongs to; without it Ray starts a local "
        "cluster of this machine's cores",
    )
    p.add_argument("--scenario", default="warehouse8", help="scenario name or path (default warehouse8)")
    p.add_argument(
        "--credit",
        type=parse_list(str),
        default=None,
        help="credit modules, comma-separated (default: the experiment's training.credit)",
    )
    p.add_argument(
        "--budgets",
        type=parse_list(whole(1, 1_000_000)),
        default=None,
        help="training budgets (episodes), comma-separated, distinct "
        "(default: the experiment's training.episodes)",
    )
    p.add_argument(
        "--seeds",
        type=seeds_text,
        default=None,
        metavar="SEEDS",
        help="training seeds: N (seed N alone), A..B (B excluded) or A..=B "
        "(default: the experiment's, else the evaluation seed)",
    )
    p.add_argument(
        "--eval-seed",
        type=whole(0, 2**32 - 1),
        default=None,
        help="evaluation seed: every fleet is evaluated on episodes seed, seed + 1, ... "
        "(default: the experiment's eval_seed)",
    )
    p.add_argument(
        "--experiment",
        default=None,
        help="experiment file, NAME (experiments/NAME.toml) or path (default: the scenario's)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a scenario or experiment key, VALUE read as TOML (may be repeated)",
    )
    p.add_argument("--csv", help="the sweep CSV to write, or to resume (required unless --list-cells)")
    p.add_argument(
        "--cpus-per-task",
        type=whole(1, 4096),
        default=1,
        help="CPUs Ray reserves for each run, and the threads the run uses (default 1)",
    )
    p.add_argument(
        "--max-retries",
        type=whole(0, 100),
        default=3,
        help="times Ray reruns a run whose worker or node died (default 3)",
    )
    p.add_argument("--list-cells", action="store_true", help="print the runs (index, module, episodes, seed) and stop")
    return p


def assignments(items: list[str]) -> dict:
    """--set KEY=VALUE items as overrides (VALUE as TOML, else a string, as the Rust CLI)."""
    import tomllib

    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set {item!r}: not KEY=VALUE")
        key, value = (part.strip() for part in item.split("=", 1))
        try:
            out[key] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = value
    return out


def run_cell(scenario, module, budget, seed, eval_seed, experiment=None, overrides=None):
    """One run of the sweep: its CSV line, and the Ray node that ran it. What a Ray task
    executes."""
    import ray

    line = _core.run_cell(scenario, module, budget, seed, eval_seed, experiment, overrides)
    return line, ray.get_runtime_context().get_node_id()


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        overrides = assignments(args.set)
        plan, eval_seeds, made_under = _core.sweep_plan(
            args.scenario, args.budgets, args.seeds, args.credit, args.eval_seed, args.experiment, overrides
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.list_cells:
        print("index,module,episodes,seed")
        for index, module, budget, seed in plan:
            print(f"{index},{module},{budget},{seed}")
        return 0
    if args.csv is None:
        print("error: --csv is required: the file the runs are written to", file=sys.stderr)
        return 2
    try:
        done = set(_core.sweep_csv_runs(args.csv, made_under))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    todo = [c for c in plan if (c[1], c[2], c[3]) not in done]
    print(
        f"sweep of {len(plan)} runs (evaluation seeds {eval_seeds[0]}..{eval_seeds[-1] + 1}); "
        f"{len(plan) - len(todo)} already in {args.csv}, {len(todo)} to run",
        flush=True,
    )
    if not todo:
        return 0

    import ray

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(
        address=args.address,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"RAYON_NUM_THREADS": str(args.cpus_per_task), "RAY_USAGE_STATS_ENABLED": "0"}},
    )
    task = ray.remote(num_cpus=args.cpus_per_task, max_retries=args.max_retries, retry_exceptions=False)(run_cell)
    started = time.time()
    pending = {
        task.remote(args.scenario, module, budget, seed, args.eval_seed, args.experiment, overrides): k
        for k, (_, module, budget, seed) in enumerate(todo)
    }
    lines: dict[int, str] = {}
    nodes: dict[str, int] = {}
    written = 0
    failed = None
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                k = pending.pop(ref)
                try:
                    lines[k], node = ray.get(ref)
                    nodes[node] = nodes.get(node, 0) + 1
                except Exception as e:  # a run that failed for good: stop, keep what is written
                    failed = failed or (todo[k], e)
                    lines[k] = None
            # Append in the sweep's order: the CSV is the Rust sweep's row for row.
            while written in lines:
                line = lines.pop(written)
                if line is None:
                    break
                _core.sweep_csv_append(args.csv, line)
                index, module, budget, seed = todo[written]
                print(f"run {index}: {line.strip()}", flush=True)
                written += 1
            if failed:
                break
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
    if failed:
        (index, module, budget, seed), e = failed
        print(f"error: run {index} ({module}, {budget} episodes, seed {seed}) failed: {e}", file=sys.stderr)
        print(f"{written} runs written to {args.csv}; rerun to resume", file=sys.stderr)
        return 1
    print(f"{written} runs in {time.time() - started:.1f} s written to {args.csv}")
    per_node = ", ".join(f"{node[:8]}: {count}" for node, count in sorted(nodes.items()))
    print(f"runs per Ray node: {per_node}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
