"""The PettingZoo environment: the API and seed tests, parity with the Rust report, clones,
and errors that carry the Rust message."""

import copy
import subprocess
import sys

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import fleetcredit


def legal_random(env, obs, rng):
    return {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}


def test_parallel_api_test_passes_on_the_warehouse():
    parallel_api_test(fleetcredit.parallel_env("warehouse8", seed=3), num_cycles=400)


def test_parallel_api_test_passes_on_the_effort_game():
    parallel_api_test(fleetcredit.parallel_env("effort4", seed=3), num_cycles=10)


def test_parallel_seed_test_passes_with_unmasked_actions_substituted():
    # PettingZoo's seed test samples actions without masks; "substitute" parks them.
    parallel_seed_test(
        lambda: fleetcredit.parallel_env("warehouse8", illegal_actions="substitute"),
        num_cycles=300,
    )


@pytest.mark.parametrize("seed", [1000, 1001])
def test_heuristic_episode_from_python_gives_the_rust_report(seed):
    env = fleetcredit.parallel_env("warehouse8")
    obs, _ = env.reset(seed=seed)
    total, steps, delivered, energy = 0.0, 0, np.zeros(8, int), np.zeros(8)
    while env.agents:
        obs, rewards, *_, infos = env.step(env.heuristic_actions())
        total += rewards["robot_0"]
        steps += 1
        delivered += [infos[a]["delivered"] for a in env.possible_agents]
        energy += [infos[a]["energy"] for a in env.possible_agents]
    report = fleetcredit.evaluate("warehouse8", "heuristic", seeds=[seed])
    episode = report["per_episode"][0]
    assert episode["seed"] == seed
    assert total == episode["return"]  # the same sum, in the same order: exact
    assert sum(delivered) == episode["orders_completed"]
    assert [r["deliveries"] for r in report["robots"]] == list(delivered)
    np.testing.assert_allclose(energy, [r["energy"] for r in report["robots"]], rtol=1e-9)
    assert steps == 300


def test_a_clone_steps_like_the_original_and_leaves_it_alone():
    env = fleetcredit.parallel_env("warehouse8", seed=5)
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(40):
        obs, *_ = env.step(legal_random(env, obs, rng))
    twin, deep = env.clone(), copy.deepcopy(env)
    assert twin.decision == env.decision == 40
    actions = []
    o = obs
    while env.agents:
        a = legal_random(env, o, rng)
        actions.append(a)
        o, r, term, *_ = env.step(a)
        actions[-1] = (a, r["robot_0"], o)
    for other in (twin, deep):
        for a, reward, o_ref in actions:
            o2, r2, *_ = other.step(a)
            assert r2["robot_0"] == reward
            for agent in o_ref:
                np.testing.assert_array_equal(o2[agent]["observation"], o_ref[agent]["observation"])
        assert not other.agents


def test_observations_stay_in_their_space_and_infos_say_who_chooses():
    env = fleetcredit.parallel_env("warehouse8", seed=2)
    obs, infos = env.reset(seed=2)
    rng = np.random.default_rng(1)
    while env.agents:
        for a in env.agents:
            assert env.observation_space(a).contains(obs[a]), (a, obs[a])
            assert infos[a]["has_choice"] == (obs[a]["action_mask"].sum() > 1)
        obs, _, _, _, infos = env.step(legal_random(env, obs, rng))
        if env.agents:
            team = infos["robot_0"]["team_orders_completed"]
            assert sum(infos[a]["delivered"] for a in env.agents) == team
    assert env.state().shape == env.state_space.shape


def test_busy_robots_may_only_continue():
    env = fleetcredit.parallel_env("warehouse8", seed=4)
    obs, _ = env.reset(seed=4)
    obs, *_ = env.step(env.heuristic_actions())
    masks = [obs[a]["action_mask"] for a in env.agents]
    busy = [m for m in masks if m.sum() == 1]
    assert busy, "after the first step some robot is on its way"
    assert all(list(m) == [0, 0, 0, 1] for m in busy)


def test_overrides_change_the_scenario():
    env = fleetcredit.parallel_env("warehouse8", seed=1, episode_s=60.0)
    env.reset(seed=1)
    steps = 0
    while env.agents:
        env.step(env.heuristic_actions())
        steps += 1
    assert steps == 60  # 60 s of one-second decisions (300 by default)
    fewer = fleetcredit.parallel_env("warehouse8", overrides={"robots.count": 4})
    assert len(fewer.possible_agents) == 4


@pytest.mark.parametrize(
    "make, expected",
    [
        (lambda: fleetcredit.parallel_env("no-such-scenario"), "scenario 'no-such-scenario' not found"),
        (lambda: fleetcredit.parallel_env("warehouse8", episode_s=-5.0), "episode_s"),
        (lambda: fleetcredit.parallel_env("warehouse8", no_such_key=1), "no_such_key"),
        (lambda: fleetcredit.parallel_env("warehouse8", episode_s="long"), "episode_s"),
        (lambda: fleetcredit.parallel_env("warehouse8", orders__pick_s__x=1), "orders.pick_s"),
        (lambda: fleetcredit.parallel_env("warehouse8", episode_s=object()), "not a scenario value"),
        (lambda: fleetcredit.parallel_env("warehouse8", seed=-1), "seed must be in"),
        (lambda: fleetcredit.parallel_env("effort-scaling"), "team-size study"),
        (lambda: fleetcredit.FleetEnv("warehouse8", illegal_actions="ignore"), "illegal_actions"),
        (lambda: fleetcredit.parallel_env("warehouse8", overrides="x"), "overrides must be a mapping"),
        (lambda: fleetcredit.parallel_env("warehouse8", overrides={1: 2}), "overrides: a key is a dotted name"),
    ],
)
def test_bad_construction_raises_the_rust_message(make, expected):
    with pytest.raises(ValueError, match=expected.replace(".", r"\.")):
        make()


def test_bad_steps_raise_and_leave_the_episode_as_it_was():
    env = fleetcredit.parallel_env("warehouse8", seed=1)
    obs, _ = env.reset(seed=1)
    obs, *_ = env.step(env.heuristic_actions())
    before = env.clone()
    busy = next(a for a in env.agents if obs[a]["action_mask"].sum() == 1)
    bad = {a: 3 for a in env.agents}
    bad[busy] = 3
    free = [a for a in env.agents if obs[a]["action_mask"][3] == 0]
    assert free
    with pytest.raises(ValueError, match="which is not available to it"):
        env.step(bad)  # continue is not a free robot's action
    with pytest.raises(ValueError, match="no action for robot_7"):
        env.step({a: 3 for a in env.agents if a != "robot_7"})
    with pytest.raises(ValueError, match="no agent named 'robot_9'"):
        env.step({**env.heuristic_actions(), "robot_9": 0})
    with pytest.raises(ValueError, match="not an action index"):
        env.step({**env.heuristic_actions(), busy: 7})
    with pytest.raises(ValueError, match="integer index"):
        env.step({**env.heuristic_actions(), busy: "pick"})
    a = env.heuristic_actions()
    _, r1, *_ = env.step(a)
    _, r2, *_ = before.step(a)
    assert r1 == r2  # the refused steps changed nothing


def test_stepping_a_finished_episode_raises():
    env = fleetcredit.parallel_env("effort4", seed=0)
    env.reset(seed=0)
    env.step({a: 0 for a in env.agents})
    with pytest.raises(ValueError, match="episode is over"):
        env.step({a: 0 for a in env.possible_agents})
    with pytest.raises(ValueError, match="no scripted heuristic"):
        env.heuristic_actions()


def test_returned_masks_are_the_callers_own():
    env = fleetcredit.parallel_env("warehouse8", seed=1, illegal_actions="substitute")
    obs, infos = env.reset(seed=1)
    obs["robot_0"]["action_mask"][:] = 0
    obs, *_ = env.step(env.heuristic_actions())  # still works: the env kept its own masks
    assert obs["robot_0"]["action_mask"].sum() >= 1


def test_copies_are_independent():
    # Pickling is test_vector.py's: it rebuilds the env from its arguments.
    env = fleetcredit.parallel_env("warehouse8", seed=1)
    env.reset(seed=1)
    shallow = copy.copy(env)
    shallow.step(shallow.heuristic_actions())
    assert (shallow.decision, env.decision) == (1, 0)


def test_spaces_are_separate_objects_per_agent_and_render_mode_none_is_accepted():
    env = fleetcredit.parallel_env("warehouse8", render_mode=None)
    a, b = env.observation_space("robot_0"), env.observation_space("robot_1")
    assert a is not b and a["observation"] is not b["observation"]
    with pytest.raises(ValueError, match="render_mode"):
        fleetcredit.parallel_env("warehouse8", render_mode="human")


@pytest.mark.parametrize(
    "call, expected",
    [
        (lambda e: e.reset(seed=-1), "seed must be in"),
        (lambda e: e.reset(seed=2**64), "seed must be in"),
        (lambda e: e.reset(seed=True), "seed must be a whole number"),
        (lambda e: e.reset(seed=1.5), "seed must be a whole number"),
        (lambda e: fleetcredit.evaluate("warehouse8", seeds=[-1]), "an episode seed"),
        (lambda e: fleetcredit.evaluate("warehouse8", seed=5), "seeds=\\[...\\]"),
    ],
)
def test_bad_numbers_name_the_argument(call, expected):
    env = fleetcredit.parallel_env("warehouse8", seed=1)
    with pytest.raises(ValueError, match=expected):
        call(env)


def test_numpy_values_are_accepted_as_overrides_and_seeds():
    env = fleetcredit.parallel_env("warehouse8", seed=np.int64(2), episode_s=np.int64(60))
    env.reset(seed=np.uint32(3))
    assert env.seed == 3


def test_step_before_reset_says_so():
    env = fleetcredit.parallel_env("warehouse8")
    with pytest.raises(ValueError, match="call reset"):
        env.step({})


def test_the_package_runs_away_from_the_source_tree(tmp_path):
    # The scenarios, experiments and layouts are built in: an empty working folder is enough.
    code = (
        "import fleetcredit\n"
        "env = fleetcredit.parallel_env('warehouse8-mixed', seed=1)\n"
        "env.reset(seed=1)\n"
        "print(env.metadata['name'])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "fleetcredit_warehouse8-mixed_v1"
    # And nothing is looked for in the source tree the wheel was built from.
    with pytest.raises(ValueError, match="<bundled>/scenarios/warehouse-nope.toml") as e:
        fleetcredit.parallel_env("warehouse-nope")
    assert "/python/" not in str(e.value) and str(e.value).count("warehouse-nope.toml") == 2


def test_a_clone_and_a_clone_of_it_draw_the_next_episode_seed_the_original_draws():
    env = fleetcredit.parallel_env("warehouse8", seed=5)
    env.reset(seed=5)
    clone = env.clone()
    clone_of_clone = clone.clone()
    env.reset()
    clone_of_clone.reset()
    clone.reset()
    assert env.seed == clone.seed == clone_of_clone.seed
    # And the generators stay independent afterwards.
    env.reset()
    clone.reset()
    assert env.seed == clone.seed
