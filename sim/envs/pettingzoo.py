"""The game as a PettingZoo ``ParallelEnv``: invader and guard are both agents.

For training a learning guard against a learning invader. Each :meth:`step` takes one action
per agent, both chosen from the same state, and advances one control period (``config.dt``,
10 ms); each action is a desired global heading (``"discrete"``: an index into the paper's 8
headings; ``"continuous"``: a heading [rad]) that the shared steering rule follows. Backends,
observations, starts, seeding and rendering are those of :mod:`sim.envs.gymnasium`, with two choices
for the guard:

- its ``"fuzzy"`` observation mirrors the invader's: the bearing from the guard to the
  territory in ``[0, 2 pi)`` and the invader's offset from the guard ``(x_I - x_G, y_I - y_G)``
  clipped to ``[-20, 20]`` units; ``"state"`` is the same both-poses vector for both agents
  (invader first);
- its reward is minus the invader's eq. (12): the game is zero-sum (paper eq. 1).

Both agents terminate together on capture or reaching and are truncated together at the time
limit; ``infos`` carry ``outcome`` and ``payoff`` for each. :meth:`state` gives the true poses
(for centralised critics). ``action_scale="unit"``, ``dtype="float32"`` and ``hold=K`` are the
options of :mod:`sim.envs.gymnasium`: both agents' actions become float32 ``Box(-1, 1)``
standing for ``pi a`` [rad], the observations (and :meth:`state`) float32, and one step holds
both actions ``K`` control periods, each agent's reward the sum of the periods' rewards.

``teams="NvM"`` (not ``1v1``) plays the team game of docs/rules.md §6 on the kinematic model
(:class:`sim.team.match.TeamMatch`: its observations and rewards): agents ``invader_0 ..
invader_{N-1}`` and ``guard_0 .. guard_{M-1}``. An invader that is captured or reaches is
terminated and leaves :attr:`agents` that step (PettingZoo's convention); the guards
terminate when no invader plays; at the time limit everyone still playing is truncated.
``infos`` carry each invader's ``outcome`` and ``payoff`` and, for the guards, the team
payoff and the reached count (``action_scale`` and ``dtype`` apply; ``hold`` is 1: the
invaders leave the game at different periods). ``teams="1v1"`` is the two-agent env above,
unchanged.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from sim.envs.gymnasium import (
    ACTION_KINDS,
    DTYPES,
    OBSERVATIONS,
    RENDER_MODES,
    ROLES,
    Match,
    action_space,
    as_dtype,
    check_action_scale,
    check_hold,
    gui_wanted,
    heading_of,
    observation_space,
    observe,
    single_env_options,
    viewer,
    with_time_limit,
)
from sim.envs.view import DisplayError, has_display, headless_message
from sim.team.match import TeamMatch
from sim.team.rules import parse_teams
from sim.util.validate import ConfigError, check_choice, optional_module

ParallelEnv = optional_module("pettingzoo", "sim.envs.pettingzoo", "gym").ParallelEnv
seeding = optional_module("gymnasium.utils.seeding", "sim.envs.pettingzoo", "gym")
spaces = optional_module("gymnasium.spaces", "sim.envs.pettingzoo", "gym")
gym_logger = optional_module("gymnasium.logger", "sim.envs.pettingzoo", "gym")

PZ_NAME = "guarding_territory_v0"
"""PettingZoo name of :class:`GuardingTerritoryParallelEnv`."""


class GuardingTerritoryParallelEnv(ParallelEnv):
    """Invader and guard as the two agents of a ``ParallelEnv`` (see the module docstring).

    Keyword arguments as :class:`sim.envs.gymnasium.GuardingTerritoryEnv` (read through
    :func:`sim.envs.gymnasium.single_env_options`: each is declared there once), without
    ``guard`` (the guard is an agent here), and ``teams``.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": PZ_NAME,
        "render_modes": list(RENDER_MODES),
        "render_fps": 100,
        "is_parallelizable": True,
    }
    possible_agents: ClassVar[list[str]] = list(ROLES)
    _no_human: str | None = None
    """Why ``render_mode="human"`` cannot show here (no display, or a team game), or None."""

    def __init__(self, *, teams: str = "1v1", **options: Any) -> None:
        if "guard" in options:
            raise ConfigError("guard: the guard is an agent of this env, not a fixed strategy")
        o = SimpleNamespace(**single_env_options(options, PZ_NAME))
        parse_teams(teams)
        self._team: TeamMatch | None = None
        self.action_scale = check_action_scale(o.action, o.action_scale)
        self.dtype = check_choice("dtype", o.dtype, DTYPES)
        self.hold = check_hold(o.hold, with_time_limit(o.config, o.time_limit))
        if teams != "1v1":
            if o.hold != 1:
                raise ConfigError(f"hold: teams={teams!r} plays hold=1 only, got {o.hold!r}")
            self._init_team(teams, o.backend, o.observation, o.action, o.start, o.region,
                            (o.reward_k, o.reward_j), with_time_limit(o.config, o.time_limit),
                            o.render_mode, o.render_size)  # fmt: skip
            return
        self.observation_kind = check_choice("observation", o.observation, OBSERVATIONS)
        self.action_kind = check_choice("action", o.action, ACTION_KINDS)
        self.render_mode = o.render_mode
        if o.render_mode == "human" and not has_display():
            # Not a window here: declared modes exclude it, and asking for it fails at the first
            # frame (PettingZoo's render_test builds the env with "human" only to read them).
            window = "a matplotlib window" if o.backend == "kinematic" else "the PyBullet GUI"
            self._no_human = headless_message(window)
            gym_logger.warn(self._no_human)
            o.render_mode = None
        self.match = Match(
            o.backend,
            with_time_limit(o.config, o.time_limit),
            physics=o.physics,
            robot_contact=o.robot_contact,
            gui=gui_wanted(o.backend, o.render_mode),
            region=o.region,
            invader_start=o.invader_start,
            guard_start=o.guard_start,
            start=o.start,
            weights=(o.reward_k, o.reward_j),
        )
        self.config = self.match.config
        self.agents: list[str] = []
        self.observation_spaces = {
            a: observation_space(o.observation, self.config, o.dtype) for a in ROLES
        }
        self.action_spaces = {a: action_space(o.action, o.action_scale) for a in ROLES}
        self.state_space = observation_space("state", self.config, o.dtype)
        modes = list(RENDER_MODES) if has_display() else ["rgb_array"]
        self.metadata = {
            **self.metadata,
            "render_modes": modes,
            "render_fps": round(1.0 / self.config.dt),
        }
        self._viewer = viewer(self.match, o.render_mode, o.render_size)
        self._rng: np.random.Generator | None = None

    def _init_team(self, teams, backend, observation, action, start, region, weights, config,
                   render_mode, render_size) -> None:  # fmt: skip
        if backend != "kinematic":
            raise ConfigError(f"backend: teams={teams!r} runs on the kinematic model only")
        if render_mode == "human":
            # Declared modes exclude it; asking for it fails at the first frame, not here
            # (PettingZoo's render_test builds the env with "human" only to read the modes).
            self._no_human = (
                f"render_mode: teams={teams!r} renders rgb_array only (top-down frames, no "
                "window), got 'human'"
            )
            gym_logger.warn(self._no_human)
        elif render_mode not in (None, "rgb_array"):
            raise ConfigError(
                f"render_mode: teams={teams!r} renders rgb_array only (top-down frames, no "
                f"window), got {render_mode!r}"
            )
        if not isinstance(render_size, int) or render_size < 32:
            raise ConfigError(f"render_size: must be an integer >= 32 px, got {render_size!r}")
        self.observation_kind = check_choice("observation", observation, OBSERVATIONS)
        self.action_kind = check_choice("action", action, ACTION_KINDS)
        self.render_mode = render_mode
        self._render_size = render_size
        self._frames = None
        self._team = TeamMatch(teams, config, start, region, weights)
        self.config = config
        n, m = self._team.n, self._team.m
        self.possible_agents = [f"invader_{i}" for i in range(n)] + [f"guard_{g}" for g in range(m)]
        self.agents = []
        state = observation_space("state", config, self.dtype, players=n + m)
        fuzzy = observation_space("fuzzy", config, self.dtype)
        obs = state if self.observation_kind == "state" else fuzzy
        self.observation_spaces = {
            agent: (state if self.observation_kind == "state" else obs)
            for agent in self.possible_agents
        }
        self.action_spaces = {
            agent: action_space(action, self.action_scale) for agent in self.possible_agents
        }
        self.state_space = state
        self.metadata = {
            **self.metadata,
            "render_modes": ["rgb_array"],
            "render_fps": round(1.0 / config.dt),
        }
        self._viewer = None
        self._rng = None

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
        if self._team is not None:
            self._team.reset(self._rng, options)
            self.agents = list(self.possible_agents)
            return self._team_observations(), self._team_infos()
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
        if self._team is not None:
            return self._team_step(actions)
        heading_i = heading_of(self.action_kind, actions["invader"], self.action_scale)
        heading_g = heading_of(self.action_kind, actions["guard"], self.action_scale)
        obs, r = self.match.step(heading_i, heading_g)
        # The held periods after the first (none by default: then the step is the period's).
        for _ in range(self.hold - 1):
            if self.match.done:
                break
            if self.render_mode == "human":
                self.render()
            obs, r_period = self.match.step(heading_i, heading_g)
            r += r_period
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

    def _team_step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        team = self._team
        n, m = team.n, team.m
        head_i = np.zeros(n)
        for i in range(n):
            agent = f"invader_{i}"
            if agent in self.agents:
                head_i[i] = heading_of(self.action_kind, actions[agent], self.action_scale)
        head_g = np.array(
            [
                heading_of(self.action_kind, actions[f"guard_{g}"], self.action_scale)
                for g in range(m)
            ]
        )
        live = list(self.agents)
        r = team.step(head_i, head_g)
        played = [i for i in range(n) if f"invader_{i}" in live]
        guard_reward = -float(np.mean(r[played])) if played else 0.0
        obs = self._team_observations(live)
        rewards, terms, truncs = {}, {}, {}
        for agent in live:
            role, k = agent.rsplit("_", 1)
            if role == "invader":
                rewards[agent] = float(r[int(k)])
                terms[agent] = team.terminated(int(k))
                truncs[agent] = team.truncated(int(k))
            else:
                rewards[agent] = guard_reward
                terms[agent] = team.over and not any(team.truncated(i) for i in range(n))
                truncs[agent] = team.over and not terms[agent]
        infos = self._team_infos(live)
        self.agents = [a for a in live if not (terms[a] or truncs[a])]
        return obs, rewards, terms, truncs, infos

    def _team_observations(self, agents: list[str] | None = None) -> dict[str, np.ndarray]:
        out = {}
        for agent in agents if agents is not None else self.agents:
            role, k = agent.rsplit("_", 1)
            out[agent] = as_dtype(
                self._team.observe(self.observation_kind, role, int(k)), self.dtype
            )
        return out

    def _team_infos(self, agents: list[str] | None = None) -> dict[str, dict[str, Any]]:
        team = self._team
        out = {}
        for agent in agents if agents is not None else self.agents:
            role, k = agent.rsplit("_", 1)
            out[agent] = team.invader_info(int(k)) if role == "invader" else team.team_info()
        return out

    def state(self) -> np.ndarray:
        """True poses ``[ix, iy, iphi, gx, gy, gphi]`` [units, rad] (in :attr:`state_space`).

        A team game: every pose, invaders then guards.
        """
        if self._team is not None:
            return as_dtype(self._team.state(), self.dtype)
        return as_dtype(observe("state", self.match._truth(), self.config), self.dtype)

    def render(self) -> np.ndarray | None:
        """A ``(render_size, render_size, 3)`` uint8 top-down image, or None (``human``).

        A team game: every invader (red) and guard (blue) at its true pose, the territory, as
        ``territory play --teams NvM --record`` draws them (``rgb_array`` only).
        """
        if self._no_human is not None:
            raise DisplayError(self._no_human)
        if self._team is not None:
            return self._team_frame()
        if self._viewer is None:
            return None
        return self._viewer.render()

    def _team_frame(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym_logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if self._frames is None:
            from sim.physics.view import TopDownView

            team = self._team
            self._frames = TopDownView(self.config, None, self._render_size, teams=(team.n, team.m))
        poses = [tuple(p) for p in (*self._team.inv, *self._team.grd)]
        return self._frames.frame_poses(poses)

    def close(self) -> None:
        if self._team is not None:
            if self._frames is not None:
                self._frames.close()
                self._frames = None
            return
        self._viewer.close()
        self.match.close()

    def _observations(self, seen) -> dict[str, np.ndarray]:
        return {
            a: as_dtype(observe(self.observation_kind, seen, self.config, a), self.dtype)
            for a in ROLES
        }

    def _infos(self) -> dict[str, dict[str, Any]]:
        return {a: self.match.info() for a in ROLES}


def parallel_env(**kwargs: Any) -> GuardingTerritoryParallelEnv:
    """PettingZoo-style constructor: ``parallel_env(backend="physics", ...)``."""
    return GuardingTerritoryParallelEnv(**kwargs)
