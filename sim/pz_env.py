"""The game as a PettingZoo ``ParallelEnv``: invader and guard are both agents.

For training a learning guard against a learning invader. Each :meth:`step` takes one action
per agent, both chosen from the same state, and advances one control period (``config.dt``,
10 ms); each action is a desired global heading (``"discrete"``: an index into the paper's 8
headings; ``"continuous"``: a heading [rad]) that the shared steering rule follows. Backends,
observations, starts, seeding and rendering are those of :mod:`sim.envs`, with two choices
for the guard:

- its ``"fuzzy"`` observation mirrors the invader's: the bearing from the guard to the
  territory in ``[0, 2 pi)`` and the invader's offset from the guard ``(x_I - x_G, y_I - y_G)``
  clipped to ``[-20, 20]`` units; ``"state"`` is the same both-poses vector for both agents
  (invader first);
- its reward is minus the invader's eq. (12): the game is zero-sum (paper eq. 1).

Both agents terminate together on capture or reaching and are truncated together at the time
limit; ``infos`` carry ``outcome`` and ``payoff`` for each. :meth:`state` gives the true poses
(for centralised critics).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.envs import (
    ACTION_KINDS,
    OBSERVATIONS,
    RENDER_MODES,
    ROLES,
    Match,
    action_space,
    gui_wanted,
    heading_of,
    observation_space,
    observe,
    viewer,
    with_time_limit,
)
from sim.physics.params import PhysicsParams
from sim.starts import TrainingRegion
from sim.validate import check_choice, optional_module

ParallelEnv = optional_module("pettingzoo", "sim.pz_env", "gym").ParallelEnv
seeding = optional_module("gymnasium.utils.seeding", "sim.pz_env", "gym")

PZ_NAME = "guarding_territory_v0"
"""PettingZoo name of :class:`GuardingTerritoryParallelEnv`."""


class GuardingTerritoryParallelEnv(ParallelEnv):
    """Invader and guard as the two agents of a ``ParallelEnv`` (see the module docstring).

    Keyword arguments as :class:`sim.envs.GuardingTerritoryEnv`, without ``guard`` (the guard
    is an agent here).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": PZ_NAME,
        "render_modes": list(RENDER_MODES),
        "render_fps": 100,
        "is_parallelizable": True,
    }
    possible_agents: ClassVar[list[str]] = list(ROLES)

    def __init__(
        self,
        *,
        backend: str = "kinematic",
        observation: str = "fuzzy",
        action: str = "discrete",
        start: str = "fixed",
        invader_start: Sequence[float] = (*DEFAULT_INVADER_START, 0.0),
        guard_start: Sequence[float] = (*DEFAULT_GUARD_START, 0.0),
        region: TrainingRegion | None = None,
        reward_k: float = 2.0,
        reward_j: float = 1.0,
        config: GameConfig | None = None,
        time_limit: float | None = None,
        physics: PhysicsParams | None = None,
        robot_contact: str | None = None,
        render_mode: str | None = None,
        render_size: int = 360,
    ) -> None:
        self.observation_kind = check_choice("observation", observation, OBSERVATIONS)
        self.action_kind = check_choice("action", action, ACTION_KINDS)
        self.render_mode = render_mode
        self.match = Match(
            backend,
            with_time_limit(config, time_limit),
            physics=physics,
            robot_contact=robot_contact,
            gui=gui_wanted(backend, render_mode),
            region=region,
            invader_start=invader_start,
            guard_start=guard_start,
            start=start,
            weights=(reward_k, reward_j),
        )
        self.config = self.match.config
        self.agents: list[str] = []
        self.observation_spaces = {a: observation_space(observation, self.config) for a in ROLES}
        self.action_spaces = {a: action_space(action) for a in ROLES}
        self.state_space = observation_space("state", self.config)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.config.dt)}
        self._viewer = viewer(self.match, render_mode, render_size)
        self._rng: np.random.Generator | None = None

    # The same space object on every call: PettingZoo seeds the spaces through these.
    def observation_space(self, agent: str):
        return self.observation_spaces[agent]

    def action_space(self, agent: str):
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start a game; ``seed`` makes a new generator, as Gymnasium's ``reset`` does."""
        if seed is not None or self._rng is None:
            self._rng, _ = seeding.np_random(seed)
        obs = self.match.reset(self._rng, options)
        self.agents = list(ROLES)
        if self.render_mode == "human":
            self.render()
        return self._observations(obs.seen), self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """One control period; ``actions`` holds one action for each live agent."""
        if not self.agents:
            raise RuntimeError("step: the game is over (or never started); call reset() first")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"actions: no action for {', '.join(missing)}")
        obs, r = self.match.step(
            heading_of(self.action_kind, actions["invader"]),
            heading_of(self.action_kind, actions["guard"]),
        )
        terminated, truncated = self.match.terminated, self.match.truncated
        result = (
            self._observations(obs.seen),
            {"invader": r, "guard": -r},
            dict.fromkeys(ROLES, terminated),
            dict.fromkeys(ROLES, truncated),
            self._infos(),
        )
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return result

    def state(self) -> np.ndarray:
        """True poses ``[ix, iy, iphi, gx, gy, gphi]`` [units, rad] (in :attr:`state_space`)."""
        return observe("state", self.match._truth(), self.config)

    def render(self) -> np.ndarray | None:
        """A ``(render_size, render_size, 3)`` uint8 top-down image, or None (``human``)."""
        return self._viewer.render()

    def close(self) -> None:
        self._viewer.close()
        self.match.close()

    def _observations(self, seen) -> dict[str, np.ndarray]:
        return {a: observe(self.observation_kind, seen, self.config, a) for a in ROLES}

    def _infos(self) -> dict[str, dict[str, Any]]:
        return {a: self.match.info() for a in ROLES}


def parallel_env(**kwargs: Any) -> GuardingTerritoryParallelEnv:
    """PettingZoo-style constructor: ``parallel_env(backend="physics", ...)``."""
    return GuardingTerritoryParallelEnv(**kwargs)
