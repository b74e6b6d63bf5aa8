"""Environment steps per second from Python with random legal actions: fleetcredit's
warehouse8 beside RWARE's large 8-agent warehouse (pip `rware`), in one run, alternating the
two so that machine noise hits both alike. Also times fleetcredit's clone().

    python python/examples/steps_per_second.py [--rounds 5] [--steps 3000] [--n-envs 16]

One step is one synchronous decision of every agent in both. They are not the same unit of
simulation: an RWARE step moves each robot one grid cell; a fleetcredit step is one
second of rapier2d physics (the scenario's decision_interval_s: 10 ticks of 0.1 s) with navigation,
batteries and orders. The script prints both rates, their ratio, and fleetcredit's simulated
seconds per wall second. It also times ``fleetcredit.VecEnv`` (``--n-envs`` worlds stepped in one
call, in parallel): its rate counts world-steps, one decision of one world's 8 robots, the unit
of the other two.
"""

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np
import rware  # noqa: F401  (registers the rware environments)

import fleetcredit


def fleetcredit_rate(steps, seed):
    env = fleetcredit.parallel_env("warehouse8", seed=seed)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    start, done = time.perf_counter(), 0
    while done < steps:
        if not env.agents:
            obs, _ = env.reset(seed=seed + done)
        actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        obs, *_ = env.step(actions)
        done += 1
    return steps / (time.perf_counter() - start)


def vector_rate(steps, seed, n_envs):
    venv = fleetcredit.VecEnv("warehouse8", n_envs=n_envs, seed=seed)
    rng = np.random.default_rng(seed)
    _, masks = venv.reset()
    calls = max(1, steps // n_envs)
    start = time.perf_counter()
    for _ in range(calls):
        # A random legal action per robot: Gumbel-max over the mask, vectorised.
        noise = rng.random(masks.shape)
        actions = np.where(masks > 0, noise, -1.0).argmax(axis=-1)
        _, masks, _, _ = venv.step(actions)
    return calls * n_envs / (time.perf_counter() - start)


def rware_rate(steps, seed):
    env = gym.make("rware-large-8ag-v2")
    env.reset(seed=seed)
    space = env.action_space
    space.seed(seed)
    start = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(space.sample())
        if terminated or truncated:
            env.reset(seed=seed + k)
    return steps / (time.perf_counter() - start)


def clone_microseconds(repeats, seed, rounds=5):
    """Medians over alternated rounds: FleetEnv.clone(), and the Rust world copy it wraps
    (the extension's Env.clone())."""
    env = fleetcredit.parallel_env("warehouse8", seed=seed)
    env.reset(seed=seed)
    for _ in range(50):
        env.step(env.heuristic_actions())

    def time_of(f):
        start = time.perf_counter()
        for _ in range(repeats):
            f()
        return (time.perf_counter() - start) / repeats * 1e6

    python, rust = [], []
    for _ in range(rounds):
        python.append(time_of(env.clone))
        rust.append(time_of(env._env.clone))
    return statistics.median(python), statistics.median(rust)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--n-envs", type=int, default=16)
    args = p.parse_args()
    fc, rw, ratio, vec, vec_ratio = [], [], [], [], []
    for r in range(args.rounds):
        a = fleetcredit_rate(args.steps, seed=r)
        b = rware_rate(args.steps, seed=r)
        v = vector_rate(args.steps, seed=r, n_envs=args.n_envs)
        fc.append(a)
        rw.append(b)
        vec.append(v)
        ratio.append(a / b)
        vec_ratio.append(v / b)
        print(
            f"round {r}: fleetcredit warehouse8 {a:8.0f} steps/s, VecEnv x{args.n_envs} {v:8.0f} world-steps/s, "
            f"rware-large-8ag-v2 {b:8.0f} steps/s, ratios {a / b:.3f} and {v / b:.3f}"
        )
    med = statistics.median
    print(f"median over {args.rounds} rounds of {args.steps} steps:")
    print(f"  fleetcredit warehouse8:  {med(fc):8.0f} steps/s ({med(fc):.0f} simulated seconds per second)")
    print(f"  rware-large-8ag-v2:      {med(rw):8.0f} steps/s")
    print(f"  ratio fleetcredit/rware: {med(ratio):.3f} (median of the per-round ratios)")
    print(f"  VecEnv x{args.n_envs}:             {med(vec):8.0f} world-steps/s, ratio to rware {med(vec_ratio):.3f}")
    python, rust = clone_microseconds(2000, 0)
    print(f"  fleetcredit clone():     {python:8.1f} us, the Rust world copy {rust:.1f} us ({python / rust:.2f}x)")


if __name__ == "__main__":
    main()
