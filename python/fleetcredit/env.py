"""The warehouse (and the effort game) as a PettingZoo ParallelEnv over the Rust core.

Every robot decides at every step. A busy robot's only legal action is ``continue``; a free
one chooses among ``pick``, ``charge`` and ``park`` as its ``action_mask`` allows. The team
is paid one shared reward, which every agent receives. The episode ends after the
scenario's ``episode_s`` simulated seconds; the observation carries the time remaining, so
the end is a termination, not a truncation.
"""

from __future__ import annotations

import json
from typing import Any, Callable, Mapping

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _core

TRUTHS = ("difference", "aristocrat", "shapley")


def _int(value: Any, what: str, top: int = 2**64 - 1) -> int:
    """A whole number in [0, top] (Python or numpy integers; not bools, floats or strings),
    or a ValueError naming ``what``."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{what} must be a whole number, not {value!r}")
    value = int(value)
    if not 0 <= value <= top:
        raise ValueError(f"{what} must be in [0, {top}], not {value}")
    return value


def _scalar(value: Any) -> Any:
    """numpy scalars as the Python values a scenario file holds."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_scalar(v) for v in value]
    return value


def _overrides(overrides: Mapping[str, Any] | None, extra: Mapping[str, Any]) -> dict:
    """Scenario overrides: a dict of dotted keys, plus keyword arguments in which ``__``
    stands for the dot (``orders__arrival_rate_per_s=0.2``)."""
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ValueError(
            f"overrides must be a mapping of dotted keys to values, such as "
            f"{{'orders.arrival_rate_per_s': 0.2}}, not {type(overrides).__name__}"
        )
    merged = {}
    for k, v in (overrides or {}).items():
        if not isinstance(k, str):
            raise ValueError(f"overrides: a key is a dotted name (a str), not {k!r}")
        merged[k] = _scalar(v)
    for key, value in extra.items():
        merged[key.replace("__", ".")] = _scalar(value)
    return merged


class FleetEnv(ParallelEnv):
    """A fleetcredit scenario as a PettingZoo ``ParallelEnv``.

    ``illegal_actions="raise"`` (the default) raises ``ValueError`` for an action the
    agent's mask does not allow, as the Rust environment does. ``"substitute"`` replaces it
    with the agent's default (``park`` where it may park, else its only action, ``continue``)
    and says so in ``infos[agent]["substituted"]``: what an unmasked sampler, such as
    PettingZoo's seed test, needs.
    """

    metadata = {"name": "fleetcredit", "render_modes": [], "is_parallelizable": True}

    def __init__(
        self,
        scenario: str = "warehouse8",
        seed: int | None = None,
        illegal_actions: str = "raise",
        overrides: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **more_overrides: Any,
    ):
        if illegal_actions not in ("raise", "substitute"):
            raise ValueError(
                f"illegal_actions must be 'raise' or 'substitute', not {illegal_actions!r}"
            )
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: fleetcredit renders nothing itself (record with the Rust CLI's --record)")
        seed = None if seed is None else _int(seed, "seed")
        # What pickling rebuilds the environment from.
        self._arguments = (scenario, seed, illegal_actions)
        self.scenario = scenario
        self.overrides = _overrides(overrides, more_overrides)
        self._env = _core.Env(scenario, seed, self.overrides)
        # PettingZoo names an environment with its version: the scenario's, bumped whenever a
        # change can move results.
        self.metadata = {**self.metadata, "name": f"fleetcredit_{self._env.name}_v{self._env.version}"}
        self._started = False
        self._illegal = illegal_actions
        # The generator of the seeds reset(None) draws; a clone holds its state and builds the
        # generator only if it draws (building one costs more than the world's copy).
        self._seeds = np.random.default_rng(self._env.seed)
        self._seeds_state = None
        self.render_mode = None
        n, k = self._env.n_agents, self._env.n_actions
        prefix = "robot" if self._env.kind == "warehouse" else "agent"
        self.possible_agents = [f"{prefix}_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.action_names = list(self._env.action_names)
        # One object per agent (sub-spaces too, so seeding one seeds only it), the same on
        # every call (PettingZoo requires it).
        self.observation_spaces = {
            a: spaces.Dict(
                {
                    "observation": spaces.Box(0.0, 1.0, (self._env.obs_dim,), np.float32),
                    "action_mask": spaces.Box(0, 1, (k,), np.int8),
                }
            )
            for a in self.possible_agents
        }
        self.action_spaces = {a: spaces.Discrete(k) for a in self.possible_agents}
        self.state_space = spaces.Box(-np.inf, np.inf, (self._env.state_dim,), np.float32)
        self._masks = np.zeros((n, k), np.int8)

    # --- PettingZoo API ------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Starts episode ``seed`` (a new one drawn from the environment's seed if None)."""
        if seed is None:
            seed = int(self._seed_generator().integers(0, 2**32))
        else:
            seed = _int(seed, "seed")
            self._seeds = np.random.default_rng(seed)
            self._seeds_state = None
        self._env.reset(seed)
        self._started = True
        self.agents = list(self.possible_agents)
        obs = self._observe()
        infos = {a: self._agent_info(i, None) for i, a in enumerate(self.agents)}
        return obs, infos

    def step(self, actions: Mapping[str, Any]):
        if not self.agents:
            raise ValueError(
                "the episode is over; reset the environment" if self._started else "call reset() before step()"
            )
        joint, substituted = self._joint(actions)
        reward, done, info = self._env.step(joint)
        obs = self._observe()
        rewards = {a: float(reward) for a in self.agents}
        terminations = {a: bool(done) for a in self.agents}
        truncations = {a: False for a in self.agents}
        infos = {
            a: self._agent_info(i, info, substituted[i]) for i, a in enumerate(self.agents)
        }
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The global state the centralized critics see (float32)."""
        return np.frombuffer(self._env.state(), np.float32).copy()

    def render(self):
        return None

    def close(self):
        pass

    # --- beyond PettingZoo ---------------------------------------------------------

    def clone(self) -> "FleetEnv":
        """An independent copy with the same state and the same future dice: stepped with the
        same actions, it gives the same rewards and observations."""
        other = object.__new__(FleetEnv)
        other.__dict__.update(self.__dict__)
        other._env = self._env.clone()
        other.agents = list(self.agents)
        other._seeds = None
        other._seeds_state = self._seeds.bit_generator.state if self._seeds is not None else self._seeds_state
        other._masks = self._masks.copy()
        return other

    def _seed_generator(self) -> np.random.Generator:
        if self._seeds is None:
            self._seeds = np.random.default_rng()
            self._seeds.bit_generator.state = self._seeds_state
            self._seeds_state = None
        return self._seeds

    def __deepcopy__(self, memo):
        return self.clone()

    def __copy__(self):
        return self.clone()

    def __reduce__(self):
        # The rapier world is not serialisable: a pickle holds the constructor's arguments and
        # unpickles to a new environment built from them (not reset, as a constructed one;
        # vectorisers that copy an env into workers, SuperSuit's among them, need only this).
        # clone() copies the state within a process.
        scenario, seed, illegal = self._arguments
        return (_rebuild, (scenario, seed, illegal, dict(self.overrides)))

    @property
    def seed(self) -> int:
        """The current episode's seed."""
        return self._env.seed

    @property
    def decision(self) -> int:
        """The decision index within the episode."""
        return self._env.decision

    @property
    def time_s(self) -> float:
        return self._env.time_s

    def dice(self) -> dict[str, float]:
        """Each agent's uniform number in [0, 1) at this decision, as ``ground_truth`` hands
        it to a Python policy: a pure function of (episode seed, decision, agent)."""
        return dict(zip(self.possible_agents, self._env.dice()))

    def heuristic_actions(self) -> dict[str, int]:
        """The scripted heuristic fleet's joint action now (warehouse scenarios)."""
        return dict(zip(self.possible_agents, self._env.heuristic_actions()))

    def tally(self) -> dict:
        """The world's own counts so far: orders, and per robot deliveries, energy, idle time."""
        return self._env.tally()

    def ground_truth(
        self,
        actions: Mapping[str, int],
        truth: str = "difference",
        policy: str | Callable = "heuristic",
        probs: Mapping[str, Any] | None = None,
        horizon: int | None = None,
        shapley_seed: int = 0,
        return_cost: bool = False,
    ):
        """Each agent's ground-truth credit for the joint action ``actions`` at this decision,
        by re-simulating clones of the world with the same dice (the environment itself is
        not changed).

        ``truth``: ``"difference"`` (G(u) - G(u with u_i -> park)), ``"aristocrat"``
        (G(u) - sum_a pi_i(a) G(u with u_i -> a); needs ``probs``, each agent's pi over the
        actions) or ``"shapley"`` (exact up to 8 choosers, 64 sampled orderings above).
        ``policy`` continues the branches after this decision: ``"heuristic"``,
        ``"uniform"``, or a callable ``policy(observations, dice) -> actions`` taking the
        observation dict as ``reset``/``step`` return it and each agent's uniform number in
        [0, 1) for this decision (draw from it, not from your own generator, and every branch
        sees the same dice). ``horizon``: decisions to simulate (None: the scenario's
        ``difference_horizon_s``; 0: to the episode's end). Agents without a real choice get
        0. With ``return_cost``, also returns (branches, decisions simulated).
        """
        if truth not in TRUTHS:
            raise ValueError(f"truth must be one of {', '.join(TRUTHS)}, not {truth!r}")
        if not self.agents:
            raise ValueError("the episode is over; reset the environment")
        if horizon is not None:
            horizon = _int(horizon, "horizon", 2**32 - 1)
        shapley_seed = _int(shapley_seed, "shapley_seed")
        joint, _ = self._joint(actions, substitute=False)
        flat = None
        if probs is not None and truth != "aristocrat":
            raise ValueError(f"probs is what the aristocrat utility needs; the {truth} truth takes none")
        if probs is not None:
            k = self._env.n_actions
            unknown = [a for a in probs if a not in self._index]
            if unknown:
                raise ValueError(f"probs names no agent {unknown[0]!r}")
            rows = []
            for a in self.possible_agents:
                if a not in probs:
                    raise ValueError(f"probs has no entry for {a}")
                try:
                    row = np.asarray(probs[a], np.float32).reshape(-1)
                except (TypeError, ValueError):
                    raise ValueError(f"probs[{a}] must be {k} numbers, not {probs[a]!r}") from None
                if row.shape != (k,):
                    raise ValueError(f"probs[{a}] has {row.size} numbers, expected {k}")
                rows.append(row)
            flat = [float(x) for x in np.concatenate(rows)]
        driver = policy
        if callable(policy):
            driver = self._adapter(policy)
        credit, branches, decisions = self._env.ground_truth(
            joint, truth, driver, flat, horizon, shapley_seed
        )
        out = dict(zip(self.possible_agents, credit))
        return (out, (branches, decisions)) if return_cost else out

    # --- helpers -------------------------------------------------------------------

    def _observe(self) -> dict:
        n, k = self._env.n_agents, self._env.n_actions
        obs = np.frombuffer(self._env.observations(), np.float32).reshape(n, -1).copy()
        self._masks = np.frombuffer(self._env.masks(), np.uint8).reshape(n, k).astype(np.int8)
        # Each agent its own mask: editing a returned array changes nothing here.
        return {
            a: {"observation": obs[i], "action_mask": self._masks[i].copy()}
            for i, a in enumerate(self.agents)
        }

    def _agent_info(self, i: int, step_info: dict | None, substituted: bool = False) -> dict:
        mask = self._masks[i]
        info = {"has_choice": bool(mask.sum() > 1), "decision": self._env.decision}
        if self._env.kind == "warehouse":
            info["time_s"] = self._env.time_s
            if step_info is not None:
                info["delivered"] = step_info["completed_by"].count(i)
                info["energy"] = step_info["energy"][i]
                info["stranded"] = i in step_info["stranded"]
                info["team_orders_completed"] = step_info["orders_completed"]
        if substituted:
            info["substituted"] = True
        return info

    def _joint(self, actions: Mapping[str, Any], substitute: bool | None = None):
        if substitute is None:
            substitute = self._illegal == "substitute"
        if not isinstance(actions, Mapping):
            raise ValueError("actions must be a dict from agent name to action index")
        unknown = [a for a in actions if a not in self._index]
        if unknown:
            raise ValueError(f"no agent named {unknown[0]!r} (agents are {self.possible_agents[0]}..)")
        missing = [a for a in self.possible_agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing[0]}: every live agent acts at every step")
        joint, substituted = [], []
        k = self._env.n_actions
        noop = self._env.noop_action
        for i, a in enumerate(self.possible_agents):
            act = actions[a]
            if isinstance(act, np.ndarray) and act.shape == ():
                act = act.item()
            if isinstance(act, (bool, np.bool_)) or not isinstance(act, (int, np.integer)):
                raise ValueError(f"{a}: an action is an integer index, not {act!r}")
            act = int(act)
            if not 0 <= act < k:
                raise ValueError(f"{a}: action {act} is not an action index (0..{k - 1})")
            legal = bool(self._masks[i][act])
            if not legal and not substitute:
                allowed = ", ".join(self.action_names[j] for j in np.flatnonzero(self._masks[i]))
                raise ValueError(
                    f"{a} was given action {act} ({self.action_names[act]}), which is not available to it (it may: {allowed})"
                )
            if substitute and not legal:
                act = noop if self._masks[i][noop] else int(np.flatnonzero(self._masks[i])[0])
            joint.append(act)
            substituted.append(substitute and not legal)
        return joint, substituted

    def _adapter(self, policy: Callable):
        agents, n, k = self.possible_agents, self._env.n_agents, self._env.n_actions

        def adapter(obs_bytes, mask_bytes, dice, decision):
            obs = np.frombuffer(obs_bytes, np.float32).reshape(n, -1).copy()
            masks = np.frombuffer(mask_bytes, np.uint8).reshape(n, k).astype(np.int8)
            view = {a: {"observation": obs[i], "action_mask": masks[i]} for i, a in enumerate(agents)}
            chosen = policy(view, dict(zip(agents, dice)))
            if not isinstance(chosen, Mapping):
                raise ValueError("a policy returns a dict from agent name to action index")
            missing = [a for a in agents if a not in chosen]
            if missing:
                raise ValueError(f"the policy gave no action for {missing[0]}")
            return [_int(chosen[a], f"the policy's action for {a}", k - 1) for a in agents]

        return adapter


def _rebuild(scenario: str, seed: int | None, illegal_actions: str, overrides: dict) -> FleetEnv:
    return FleetEnv(scenario, seed, illegal_actions=illegal_actions, overrides=overrides)


def parallel_env(scenario: str = "warehouse8", seed: int | None = None, **overrides: Any) -> FleetEnv:
    """A fleetcredit scenario as a PettingZoo ParallelEnv: ``scenario`` is a name
    (``warehouse8``, ``effort4``, ...) or a path to a scenario file; ``overrides`` replace
    values of the file (``episode_s=300``, ``orders__arrival_rate_per_s=0.2``, or
    ``overrides={"orders.arrival_rate_per_s": 0.2}``); ``illegal_actions`` is passed on."""
    return FleetEnv(scenario, seed, **overrides)


def evaluate(scenario: str, policy: str = "heuristic", seeds=(1,), **overrides: Any) -> dict:
    """The Rust report of a scripted fleet (``heuristic`` or ``random``) on episode ``seeds``,
    as ``fleetcredit --policy POLICY --json`` writes it for one fleet."""
    if "seed" in overrides:
        raise ValueError("evaluate takes the episodes as seeds=[...], not seed=")
    over = _overrides(overrides.pop("overrides", None), overrides)
    seeds = [_int(s, "an episode seed") for s in seeds]
    return json.loads(_core.evaluate_scripted(scenario, policy, seeds, over))
