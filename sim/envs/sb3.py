"""The batched game as a Stable-Baselines3 ``VecEnv``: one learning agent per game.

:class:`BatchVecEnv` wraps a :class:`sim.envs.vector.Batch` with one learning agent (``1v1``
either side, or a team game where one player learns against the fixed side) so that SB3's
algorithms collect ``B`` transitions per step from one compiled call. SB3's conventions: a game
that ends starts again in the same step, its last observation in
``infos[b]["terminal_observation"]`` and ``infos[b]["TimeLimit.truncated"]`` true when it ran
out of time; ``reset()`` returns the observations only and takes the seeds of :meth:`seed`.
Every info carries ``payoff`` [units], ``outcome`` and ``steps`` (control periods of the game);
:attr:`BatchVecEnv.control_steps` counts the periods played in all. Needs the ``deep`` extra.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from sim.core.rules import OUTCOME_NAMES
from sim.envs.gymnasium import observation_space
from sim.envs.vector import Batch
from sim.util.validate import ConfigError, optional_module

VecEnv = optional_module("stable_baselines3.common.vec_env", "sim.envs.sb3", "deep").VecEnv
spaces = optional_module("gymnasium.spaces", "sim.envs.sb3", "deep")


class BatchVecEnv(VecEnv):
    """``batch.num_envs`` games as one SB3 ``VecEnv`` (see the module docstring)."""

    def __init__(self, batch: Batch) -> None:
        if batch.num_agents != 1:
            raise ConfigError(
                f"batch: the SB3 adapter takes one learning agent per game, got "
                f"{batch.num_agents} ({', '.join(batch.agents)})"
            )
        self.batch = batch
        players = batch.n + batch.m
        space = observation_space(batch.observation, batch.config, batch.dtype.name, players)
        if batch.action == "discrete":
            action_space = spaces.Discrete(8)
        elif batch.action_scale == "unit":
            action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        else:
            action_space = spaces.Box(-np.pi, np.pi, shape=(1,), dtype=np.float64)
        self.render_mode = None  # the batch does not render
        super().__init__(batch.num_envs, space, action_space)
        self._actions: np.ndarray | None = None
        self._last_steps = np.zeros(batch.num_envs, dtype=np.int64)
        self.control_steps = 0
        """Control periods played by every game together since construction [-]."""

    def reset(self) -> np.ndarray:
        seeds = [s for s in self._seeds if s is not None] if self._seeds else []
        if seeds:
            if len(seeds) != self.num_envs:
                raise ConfigError("seed: give one seed (or None) for every env")
            for b, s in enumerate(seeds):
                self.batch.reseed(b, int(s))
        self._reset_seeds()
        obs, _ = self.batch.reset()
        self._last_steps[:] = 0
        return obs[:, 0]

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        self._actions = a.reshape(self.num_envs, 1)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait: call step_async first")
        obs, rewards, terminated, truncated, info = self.batch.step(self._actions)
        self._actions = None
        steps = info["steps"]
        self.control_steps += int((steps - self._last_steps).sum())
        done = info["done"]
        self._last_steps = np.where(done, 0, steps)
        infos: list[dict[str, Any]] = []
        payoff, outcome = info["payoff"][:, 0], info["outcome"][:, 0]
        for b in range(self.num_envs):
            entry = {
                "payoff": float(payoff[b]),
                "outcome": OUTCOME_NAMES[int(outcome[b])],
                "steps": int(steps[b]),
            }
            if done[b]:
                entry["terminal_observation"] = info["final_observation"][b, 0]
                entry["TimeLimit.truncated"] = bool(truncated[b, 0] and not terminated[b, 0])
            infos.append(entry)
        return obs[:, 0], rewards[:, 0].astype(np.float32), done.copy(), infos

    def close(self) -> None:
        self.batch.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list:
        raise AttributeError(f"env_method: the batch has no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: int | Iterable[int] | None) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)
