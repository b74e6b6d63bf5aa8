"""Established libraries training on fleetcredit, as docs/python.md's recipes do.

SuperSuit turns the PettingZoo env into a vector env of its agents (the env is copied into
it by pickling); Stable-Baselines3's PPO trains one shared policy on it. RLlib's PPO trains one
policy shared by the robots through its PettingZoo wrapper. Without torch, stable-baselines3,
supersuit or ray[rllib] these tests skip, unless ``FLEETCREDIT_REQUIRE_LIBRARIES=1`` (as CI
sets it), which makes that a failure.
"""

import os

import numpy as np
import pytest

import fleetcredit


def _require(name):
    try:
        return __import__(name)
    except ImportError:
        if os.environ.get("FLEETCREDIT_REQUIRE_LIBRARIES") == "1":
            raise
        pytest.skip(f"{name} is not installed")


def _sb3_vec_env(n_copies):
    ss = _require("supersuit")
    env = fleetcredit.parallel_env("warehouse8", seed=3, illegal_actions="substitute")
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(vec, n_copies, num_cpus=0, base_class="stable_baselines3")


def test_supersuit_stable_baselines3_ppo_trains():
    _require("torch")
    sb3 = _require("stable_baselines3")
    import torch

    torch.manual_seed(0)
    env = _sb3_vec_env(2)
    # Two worlds of eight robots: 16 agent slots per vector step.
    assert env.num_envs == 16
    model = sb3.PPO("MultiInputPolicy", env, n_steps=32, batch_size=128, n_epochs=2, verbose=0)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=2 * 32 * 16)
    assert model.num_timesteps >= 2 * 32 * 16
    changed = [not torch.equal(a, b.detach()) for a, b in zip(before, model.policy.parameters())]
    assert any(changed), "two PPO iterations moved no parameter"
    obs = env.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (16,)
    assert np.all((0 <= actions) & (actions < 4))
    env.close()


def test_supersuit_vector_env_substitutes_illegal_actions():
    _require("supersuit")
    env = _sb3_vec_env(1)
    obs = env.reset()
    assert obs["observation"].shape[0] == 8
    # `pick` (0) for everyone: busy robots get `continue` instead, and say so.
    _, rewards, dones, infos = env.step(np.zeros(8, dtype=np.int64))
    assert rewards.shape == (8,) and np.all(rewards == rewards[0])
    masks = obs["action_mask"]
    for i in range(8):
        assert bool(infos[i].get("substituted", False)) == (masks[i][0] == 0)
    env.close()


def test_rllib_ppo_trains_a_shared_policy():
    _require("torch")
    _require("ray.rllib")
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.connectors.env_to_module import FlattenObservations
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    # As docs/python.md's recipe: RLlib samples without the mask, so illegal actions are
    # substituted; one policy shared by the eight robots; the Dict observation flattened.
    register_env(
        "fleetcredit-warehouse8",
        lambda cfg: ParallelPettingZooEnv(
            fleetcredit.parallel_env("warehouse8", seed=3, illegal_actions="substitute")
        ),
    )
    config = (
        PPOConfig()
        .environment("fleetcredit-warehouse8")
        .multi_agent(policies={"robots"}, policy_mapping_fn=lambda agent_id, episode, **kw: "robots")
        .env_runners(
            num_env_runners=0,
            env_to_module_connector=lambda env, spaces, device: FlattenObservations(multi_agent=True),
        )
        .training(train_batch_size_per_learner=256, minibatch_size=128, num_epochs=1)
        .debugging(seed=0)
    )
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        algo = config.build_algo()
        first = algo.train()
        second = algo.train()
        steps = second["env_runners"]["num_env_steps_sampled_lifetime"]
        assert steps >= 2 * 256, steps
        assert first["learners"]["robots"]["num_module_steps_trained"] > 0
        algo.stop()
    finally:
        ray.shutdown()
