"""Ground-truth credit from Python: the simulator's difference, aristocrat and Shapley credit,
checked against explicit re-simulation with clones."""

import numpy as np
import pytest

import fleetcredit


def dice_policy(obs, dice):
    """Picks among the legal actions with the decision's dice: a stochastic policy whose
    branches share their random numbers."""
    out = {}
    for a, o in obs.items():
        legal = np.flatnonzero(o["action_mask"])
        out[a] = int(legal[min(int(dice[a] * len(legal)), len(legal) - 1)])
    return out


def branch_return(env, joint, horizon, policy):
    """G(joint): the discounted return of a clone that takes `joint`, then `policy`."""
    branch = env.clone()
    gamma = branch._env.gamma
    obs, r, *_ = branch.step(joint)
    g, discount = r["robot_0"], gamma
    for _ in range(horizon - 1):
        if not branch.agents:
            break
        if policy == "heuristic":
            actions = branch.heuristic_actions()
        else:
            actions = policy(obs, branch.dice())
        obs, r, *_ = branch.step(actions)
        g += discount * r["robot_0"]
        discount *= gamma
    return g


def a_decision_with_choosers(seed, steps=25):
    env = fleetcredit.parallel_env("warehouse8", seed=seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step(env.heuristic_actions())
    # On to the next decision where at least two robots choose.
    while sum(obs[a]["action_mask"].sum() > 1 for a in env.agents) < 2:
        obs, *_ = env.step(env.heuristic_actions())
    joint = env.heuristic_actions()
    choosers = [a for a in env.agents if obs[a]["action_mask"].sum() > 1]
    return env, obs, joint, choosers


@pytest.mark.parametrize("policy", ["heuristic", dice_policy])
def test_difference_equals_explicit_resimulation(policy):
    env, obs, joint, choosers = a_decision_with_choosers(seed=11)
    assert choosers
    horizon = env._env.horizon
    d = env.ground_truth(joint, "difference", policy=policy)
    actual = branch_return(env, joint, horizon, policy)
    for a in env.possible_agents:
        if a not in choosers:
            assert d[a] == 0.0
            continue
        parked = {**joint, a: 2}
        assert d[a] == pytest.approx(actual - branch_return(env, parked, horizon, policy), abs=1e-9)
    decision = env.decision
    env.ground_truth(joint, "shapley")
    assert env.decision == decision  # the environment itself did not move


def test_shapley_credit_is_efficient():
    env, _, joint, choosers = a_decision_with_choosers(seed=12)
    phi, (branches, _) = env.ground_truth(joint, "shapley", horizon=20, return_cost=True)
    everyone = branch_return(env, joint, 20, "heuristic")
    nobody = branch_return(env, {**joint, **{a: 2 for a in choosers}}, 20, "heuristic")
    assert sum(phi.values()) == pytest.approx(everyone - nobody, abs=1e-9)
    assert branches <= 2 ** len(choosers)


def test_aristocrat_needs_pi_and_is_zero_for_a_certain_policy():
    env, _, joint, choosers = a_decision_with_choosers(seed=13)
    with pytest.raises(ValueError, match="needs probs"):
        env.ground_truth(joint, "aristocrat")
    one_hot = {a: np.eye(4)[joint[a]] for a in env.possible_agents}
    au = env.ground_truth(joint, "aristocrat", probs=one_hot)
    assert all(v == pytest.approx(0.0, abs=1e-12) for v in au.values())
    uniform = {a: np.ones(4) for a in env.possible_agents}
    au = env.ground_truth(joint, "aristocrat", probs=uniform, horizon=10)
    assert any(abs(au[a]) > 0 for a in choosers)


def test_effort_game_difference_is_each_agents_net_value():
    env = fleetcredit.parallel_env("effort4", seed=7)
    env.reset(seed=7)
    joint = {a: 0 for a in env.possible_agents}
    d = env.ground_truth(joint, "difference", policy="uniform")
    # effort4: values [1.0, 0.1, 0.1, 0.1], cost 0.25; the noise cancels (common dice).
    expected = [0.75, -0.15, -0.15, -0.15]
    assert [d[a] for a in env.possible_agents] == pytest.approx(expected, abs=1e-12)


def test_a_failing_python_policy_raises_its_own_error():
    env, _, joint, _ = a_decision_with_choosers(seed=14)

    def broken(obs, dice):
        raise KeyError("my policy broke")

    with pytest.raises(KeyError, match="my policy broke"):
        env.ground_truth(joint, "difference", policy=broken)

    def illegal(obs, dice):
        return {a: 0 for a in obs}  # pick, even for busy robots

    with pytest.raises(ValueError, match="not available to it"):
        env.ground_truth(joint, "difference", policy=illegal)
    with pytest.raises(ValueError, match="truth must be one of"):
        env.ground_truth(joint, "wonderful")
    with pytest.raises(ValueError, match="policy 'greedy'"):
        env.ground_truth(joint, "difference", policy="greedy")


def test_bad_ground_truth_arguments_name_the_argument():
    env, _, joint, _ = a_decision_with_choosers(seed=15)
    with pytest.raises(ValueError, match="horizon must be in"):
        env.ground_truth(joint, "difference", horizon=-1)
    with pytest.raises(ValueError, match="the difference truth takes none"):
        env.ground_truth(joint, "difference", probs={a: np.ones(4) for a in env.possible_agents})
    with pytest.raises(ValueError, match="probs names no agent 'robot_99'"):
        env.ground_truth(joint, "aristocrat", probs={"robot_99": np.ones(4)})

    def fractional(obs, dice):
        return {a: 2.7 for a in obs}

    with pytest.raises(ValueError, match="must be a whole number"):
        env.ground_truth(joint, "difference", policy=fractional)


def test_a_failing_policy_stops_the_branches_at_once():
    env = fleetcredit.parallel_env("warehouse8", seed=16)
    env.reset(seed=16)
    joint = {a: 0 for a in env.agents}  # all eight choose: 256 coalitions
    calls = []

    def boom(obs, dice):
        calls.append(1)
        raise RuntimeError("bad policy")

    import time

    started = time.perf_counter()
    env.ground_truth(joint, "shapley", policy=dice_policy, horizon=60)
    full = time.perf_counter() - started
    started = time.perf_counter()
    with pytest.raises(RuntimeError, match="bad policy"):
        env.ground_truth(joint, "shapley", policy=boom, horizon=60)
    failed = time.perf_counter() - started
    assert len(calls) == 1
    # No branch runs on after the first error (before, they all ran on fallback actions).
    assert failed < full / 10, (failed, full)


def test_branches_run_without_the_gil_and_ctrl_c_stops_them():
    import os
    import signal
    import threading
    import time

    env = fleetcredit.parallel_env("warehouse16", seed=1)
    env.reset(seed=1)
    joint = {a: 0 for a in env.agents}  # every robot picks: 16 choosers, sampled Shapley
    ticks = []
    running = threading.Event()
    running.set()

    def tick():
        while running.is_set():
            ticks.append(1)
            time.sleep(0.001)

    ticker = threading.Thread(target=tick)
    ticker.start()
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    started = time.time()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            env.ground_truth(joint, "shapley", horizon=0)  # about 30 s uninterrupted
    finally:
        running.clear()
        ticker.join()
        timer.cancel()
    assert time.time() - started < 5.0
    assert len(ticks) > 50  # the other thread ran while the branches did
