"""fleetcredit from Python: the warehouse robot fleet (and the effort game) as a PettingZoo
ParallelEnv, with clones that share the future dice and the simulator's ground-truth credit.

    import fleetcredit
    env = fleetcredit.parallel_env("warehouse8", seed=1)
    obs, infos = env.reset(seed=1)

``fleetcredit.VecEnv`` steps many worlds in one call with NumPy arrays in and out;
``python -m fleetcredit.sweep`` runs the budget sweep as Ray tasks.
"""

from .env import FleetEnv, evaluate, parallel_env
from .vector import VecEnv

__all__ = ["FleetEnv", "VecEnv", "evaluate", "parallel_env"]
