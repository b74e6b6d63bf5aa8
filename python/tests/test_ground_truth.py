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
