"""The vectorised environment: the same worlds as the PettingZoo environment stepped one by
one, same-step auto-reset, checked actions, the choosers-only step, pickling, and the same
arrays on one thread and on two."""

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import fleetcredit


def random_legal(masks, rng):
    """One legal action per agent, drawn uniformly."""
    out = np.zeros(masks.shape[:2], np.int64)
    for w in range(masks.shape[0]):
        for i in range(masks.shape[1]):
            out[w, i] = rng.choice(np.flatnonzero(masks[w, i]))
    return out


def test_each_world_is_the_parallel_env_on_its_own_episode():
    venv = fleetcredit.VecEnv("warehouse8", n_envs=3, seed=40)
    obs, masks = venv.reset()
    assert obs.shape == (3, 8, venv.obs_dim) and obs.dtype == np.float32
    assert masks.shape == (3, 8, venv.n_actions)
    singles = [fleetcredit.parallel_env("warehouse8") for _ in range(3)]
    single_obs = [env.reset(seed=40 + w)[0] for w, env in enumerate(singles)]
    rng = np.random.default_rng(0)
    for _ in range(60):
        for w, env in enumerate(singles):
            for i, a in enumerate(env.possible_agents):
                np.testing.assert_array_equal(obs[w, i], single_obs[w][a]["observation"])
                np.testing.assert_array_equal(masks[w, i], single_obs[w][a]["action_mask"])
        actions = random_legal(masks, rng)
        obs, masks, rewards, dones = venv.step(actions)
        for w, env in enumerate(singles):
            single_obs[w], r, *_ = env.step(dict(zip(env.possible_agents, map(int, actions[w]))))
            assert rewards[w] == r[env.possible_agents[0]]
        assert not dones.any()
    assert venv.seeds == [40, 41, 42]


def test_a_finished_world_starts_its_next_episode_in_the_same_step():
    venv = fleetcredit.VecEnv("warehouse8", n_envs=2, seed=7, episode_s=5.0)
    _, masks = venv.reset()
    steps = 0
    while True:
        obs, masks, _, dones = venv.step(venv.forced_actions())
        steps += 1
        if dones.any():
            break
        assert steps < 100, "the 5 s episode ended"
    assert dones.all(), "both worlds end together"
    assert venv.seeds == [9, 10], "next episode: its seed plus n_envs"
    fresh = fleetcredit.parallel_env("warehouse8", episode_s=5.0)
    first, _ = fresh.reset(seed=9)
    for i, a in enumerate(fresh.possible_agents):
        np.testing.assert_array_equal(obs[0, i], first[a]["observation"])


def test_an_unavailable_action_names_its_world_and_agent_and_steps_nothing():
    venv = fleetcredit.VecEnv("warehouse8", n_envs=2, seed=1)
    obs, masks = venv.reset()
    before = obs.copy()
    actions = venv.forced_actions()
    busy = np.argwhere(masks[1].sum(axis=-1) == 1)
    agent = int(busy[0][0]) if len(busy) else 0
    bad = int(np.flatnonzero(masks[1, agent] == 0)[0]) if (masks[1, agent] == 0).any() else 99
    actions[1, agent] = bad
    with pytest.raises(ValueError, match=f"world 1, agent {agent}: action {bad} is not available"):
        venv.step(actions)
    with pytest.raises(ValueError, match="shape"):
        venv.step(actions[:1])
    with pytest.raises(ValueError, match="n_envs"):
        fleetcredit.VecEnv("warehouse8", n_envs=0)
    now, _ = venv._observe()
    np.testing.assert_array_equal(now, before)


def test_stepping_the_choosers_only_is_the_full_step():
    a = fleetcredit.VecEnv("warehouse8", n_envs=4, seed=3)
    b = fleetcredit.VecEnv("warehouse8", n_envs=4, seed=3)
    a.reset()
    _, masks = b.reset()
    rng = np.random.default_rng(1)
    chose = 0
    for _ in range(40):
        where = np.argwhere(a.choices())
        picks = np.array(
            [rng.choice(np.flatnonzero(masks[w, i])) for w, i in where], np.int64
        )
        chose += len(picks)
        joint = b.forced_actions()
        joint[where[:, 0], where[:, 1]] = picks
        oa, _, ra, _ = a.step_choosers(picks)
        ob, masks, rb, _ = b.step(joint)
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
    assert 0 < chose < 40 * 4 * 8, "some agents chose, most were busy"


def test_environments_pickle_to_new_ones_built_from_their_arguments():
    env = fleetcredit.parallel_env("warehouse8", seed=5, orders__arrival_rate_per_s=0.3)
    env.reset(seed=5)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.overrides == env.overrides == {"orders.arrival_rate_per_s": 0.3}
    fresh = fleetcredit.parallel_env("warehouse8", seed=5, orders__arrival_rate_per_s=0.3)
    a, _ = copy.reset(seed=11)
    b, _ = fresh.reset(seed=11)
    for agent in env.possible_agents:
        np.testing.assert_array_equal(a[agent]["observation"], b[agent]["observation"])
    venv = pickle.loads(pickle.dumps(fleetcredit.VecEnv("warehouse8", n_envs=2, seed=8)))
    obs, _ = venv.reset()
    assert venv.seeds == [8, 9] and obs.shape[0] == 2


SCRIPT = """
import hashlib, numpy as np, fleetcredit
venv = fleetcredit.VecEnv("warehouse8", n_envs=6, seed=20, episode_s=30.0)
obs, masks = venv.reset()
h = hashlib.sha256()
for _ in range(60):
    obs, masks, r, d = venv.step(venv.forced_actions())
    h.update(obs.tobytes()); h.update(r.tobytes()); h.update(d.tobytes())
print(h.hexdigest())
"""


def test_the_same_seed_gives_the_same_arrays_on_one_thread_and_on_two():
    def run(threads):
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return out.stdout.strip()

    assert run("1") == run("2")
