"""RWARE's cost against team size: CPU microseconds per agent-step of `rware.Warehouse` with
random actions, on warehouses scaled with the team (shelf rows per 8 agents kept, as its
large layout: 3 columns, column height 8, one shelf row per 4 agents up to its largest).

    python python/examples/rware_scaling.py --steps 300 > results/rware_scaling.txt

Each size is measured `--repeats` times (a fresh warehouse each time, the same seed); the
median is printed beside the smallest and largest.

An RWARE step moves each agent one grid cell (or turns it); fleetcredit's unit is a simulated
robot-second (ten rapier ticks and a decision), so compare the curves' shapes, not the levels.
"""

import argparse
import statistics
import time

from importlib.metadata import version

import numpy as np
from rware.warehouse import RewardType, Warehouse


def measure(n_agents: int, steps: int) -> float:
    rows = max(1, n_agents // 4)
    env = Warehouse(
        shelf_columns=3,
        column_height=8,
        shelf_rows=rows,
        n_agents=n_agents,
        msg_bits=0,
        sensor_range=1,
        request_queue_size=max(2, n_agents // 4),
        max_inactivity_steps=None,
        max_steps=None,
        reward_type=RewardType.INDIVIDUAL,
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.process_time()
    for _ in range(steps):
        env.step(tuple(int(a) for a in rng.integers(0, 5, n_agents)))
    return 1e6 * (time.process_time() - start) / (steps * n_agents)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--agents", default="8,64,128,256")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"rware {version('rware')}, {args.steps} steps, {args.repeats} repeats per size")
    print("agents us_per_agent_step_median min max")
    for n in (int(a) for a in args.agents.split(",")):
        runs = [measure(n, args.steps) for _ in range(args.repeats)]
        print(f"{n} {statistics.median(runs):.1f} {min(runs):.1f} {max(runs):.1f}")


if __name__ == "__main__":
    main()
