"""Many worlds of one scenario stepped in one call, with NumPy arrays in and out.

    venv = fleetcredit.VecEnv("warehouse8", n_envs=16, seed=0)
    obs, masks = venv.reset()                      # (16, 8, obs_dim) float32, (16, 8, 4) int8
    obs, masks, rewards, dones = venv.step(actions)  # actions: (16, 8) integers

The worlds are stepped in parallel in Rust with the GIL released. World ``i`` starts on
episode ``seed + i``; a world whose episode ends is reset in the same step to its episode seed
plus ``n_envs``, and the observation returned for it is the new episode's first (``dones``
says which). The same seed gives the same arrays on any thread count.

Most robots are busy at most decisions (their only legal action is ``continue``).
``choices()`` marks the agents with a real choice, and ``step_choosers(actions)`` takes one
action per such agent (in the order of ``numpy.argwhere(choices())``) and gives everyone else
its only action, so a learner stores and acts for the choosers only.

The returned arrays are read-only views of the step's output (no copy); copy one to write to
it. Pickling a VecEnv pickles its arguments: it unpickles to new worlds built from them.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from . import _core
from .env import _int, _overrides


class VecEnv:
    """``n_envs`` worlds of ``scenario`` (a name or a scenario file), with ``overrides`` applied
    as ``parallel_env`` takes them."""

    def __init__(
        self,
        scenario: str = "warehouse8",
        n_envs: int = 8,
        seed: int = 0,
        overrides: Mapping[str, Any] | None = None,
        **more_overrides: Any,
    ):
        n_envs = _int(n_envs, "n_envs", 65_536)
        self._seed = _int(seed, "seed")
        self.scenario = scenario
        self.overrides = _overrides(overrides, more_overrides)
        self._core = _core.VecEnv(scenario, n_envs, self.overrides)
        self.n_envs = n_envs
        self.n_agents = self._core.n_agents
        self.n_actions = self._core.n_actions
        self.obs_dim = self._core.obs_dim
        self.state_dim = self._core.state_dim
        self.action_names = list(self._core.action_names)
        self.name = f"fleetcredit_{self._core.name}_v{self._core.version}"
        self._masks: np.ndarray | None = None

    # --- arrays ---------------------------------------------------------------------

    def _observe(self) -> tuple[np.ndarray, np.ndarray]:
        m, n = self.n_envs, self.n_agents
        obs = np.frombuffer(self._core.observations(), np.float32).reshape(m, n, self.obs_dim)
        masks = np.frombuffer(self._core.masks(), np.int8).reshape(m, n, self.n_actions)
        self._masks = masks
        return obs, masks

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Starts world ``i`` on episode ``seed + i`` (the constructor's seed if None)."""
        if seed is not None:
            self._seed = _int(seed, "seed")
        self._core.reset(self._seed)
        return self._observe()

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One decision of every world. ``actions``: ``(n_envs, n_agents)`` integers, each
        available to its agent. Returns observations, masks, team rewards ``(n_envs,)`` and
        done flags ``(n_envs,)``."""
        if self._masks is None:
            raise ValueError("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.n_envs, self.n_agents):
            raise ValueError(f"actions have shape {a.shape}; expected ({self.n_envs}, {self.n_agents})")
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions are integer indices, not {a.dtype}")
        rewards, dones = self._core.step(np.ascontiguousarray(a, dtype="<i8").tobytes())
        obs, masks = self._observe()
        return (
            obs,
            masks,
            np.frombuffer(rewards, np.float64),
            np.frombuffer(dones, np.uint8).astype(bool),
        )

    def choices(self) -> np.ndarray:
        """``(n_envs, n_agents)`` bools: the agents with two or more legal actions now."""
        if self._masks is None:
            raise ValueError("call reset() first")
        return self._masks.sum(axis=-1) > 1

    def forced_actions(self) -> np.ndarray:
        """``(n_envs, n_agents)``: every agent's first legal action (a busy agent's only one)."""
        if self._masks is None:
            raise ValueError("call reset() first")
        return np.argmax(self._masks, axis=-1)

    def step_choosers(self, actions: Any):
        """``step`` with one action per agent that has a choice, in the order of
        ``numpy.argwhere(choices())``; every other agent takes its only action."""
        where = np.argwhere(self.choices())
        a = np.asarray(actions).reshape(-1)
        if a.shape[0] != where.shape[0]:
            raise ValueError(f"{a.shape[0]} actions for {where.shape[0]} agents with a choice")
        joint = self.forced_actions()
        joint[where[:, 0], where[:, 1]] = a
        return self.step(joint)

    def state(self) -> np.ndarray:
        """``(n_envs, state_dim)``: each world's global state, as the centralized critics see it."""
        return np.frombuffer(self._core.states(), np.float32).reshape(self.n_envs, self.state_dim)

    @property
    def seeds(self) -> list[int]:
        """Each world's current episode seed."""
        return list(self._core.seeds)

    def __reduce__(self):
        return (_rebuild, (self.scenario, self.n_envs, self._seed, dict(self.overrides)))


def _rebuild(scenario: str, n_envs: int, seed: int, overrides: dict) -> VecEnv:
    return VecEnv(scenario, n_envs, seed, overrides=overrides)
