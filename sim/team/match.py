"""One team game at a time, step by step from every player's heading: the team's RL view.

:class:`TeamMatch` is to the team game (docs/rules.md §6) what :class:`sim.envs.gymnasium.Match` is
to the two-player game: it places the players (the team's default starts, or random starts in
the paper's regions, :meth:`sim.core.starts.TrainingRegion.draw_team`), advances one control period
from one desired heading per player still playing, checks every invader on the true poses,
and gives each player its observation and reward. The PettingZoo team env
(:mod:`sim.envs.pettingzoo` with ``teams="NvM"``) is built on it.

- **Observations**: ``fuzzy`` for invader ``i`` is ``(theta, d1, d2)`` against its most
  constraining guard (:func:`sim.team.rules.constraining_guard`, the learning invaders' input); for
  guard ``g`` the bearing from it to T and the offset of the nearest invader still playing.
  ``state`` is every pose, invaders then guards (headings wrapped into ``(-pi, pi]``).
- **Rewards**: invader ``i``'s is eq. (12) against the guard it was observing at the start of
  the step (the learning invaders' reward); every guard's is minus the mean of the rewards of
  the invaders that played the step (zero-sum for the team).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.core.config import GameConfig
from sim.core.geometry import wrap_angle
from sim.core.inputs import position_reward, state_inputs
from sim.core.kinematics import steer
from sim.core.rules import OUTCOME_NAMES, REACHED, RUNNING, TIMEOUT, payoff
from sim.core.starts import TrainingRegion
from sim.team.backend import KinematicTeamBackend
from sim.team.rules import (
    TeamConfig,
    constraining_guard,
    draw_team_starts,
    nearest_invader,
    new_team_workspace,
    pair_tables,
    parse_teams,
    update_outcomes,
)
from sim.util.validate import check_choice

D_LIMIT = 20.0
"""Clip of the fuzzy observation's offsets [units] (docs/rules.md §3)."""
START_KINDS = ("fixed", "random")


class TeamMatch:
    """An ``NvM`` team game on the kinematic model, one control period per :meth:`step`."""

    def __init__(
        self,
        teams: str,
        config: GameConfig,
        start: str = "fixed",
        region: TrainingRegion | None = None,
        weights: tuple[float, float] = (2.0, 1.0),
    ) -> None:
        self.n, self.m = parse_teams(teams)
        self.teams = teams
        self.config = config
        self.start = check_choice("start", start, START_KINDS)
        self.region = region or TrainingRegion()
        self.weights = weights
        self._p = config.kernel()
        self._ws = new_team_workspace()
        self._backend = KinematicTeamBackend(config)
        self._fixed = TeamConfig(teams, game=config).start_arrays()
        self.inv = np.zeros((self.n, 3))
        self.grd = np.zeros((self.m, 3))
        self.status = np.zeros(self.n, dtype=np.int64)
        self.finished = np.zeros(self.n, dtype=np.int64)
        self.steps = 0
        self._against = np.zeros(self.n, dtype=np.int64)

    def terminated(self, i: int) -> bool:
        """Invader ``i`` was captured or reached."""
        # Python bools: the multi-agent APIs (PettingZoo's AEC test) check for True or False.
        return bool(self.status[i] != RUNNING and self.status[i] != TIMEOUT)

    def truncated(self, i: int) -> bool:
        """Invader ``i`` was still playing at the time limit."""
        return bool(self.status[i] == TIMEOUT)

    @property
    def over(self) -> bool:
        """No invader plays any more."""
        return not bool(np.any(self.status == RUNNING))

    def reset(self, rng: np.random.Generator, options: dict[str, Any] | None = None) -> None:
        """A new game from the fixed starts or from starts drawn with ``rng`` (no options used)."""
        if self.start == "fixed":
            inv, grd = (a.copy() for a in self._fixed)
        elif self.region.anywhere:
            # Anywhere in the arena: the start rules hold for every player (the league's draw).
            invaders, guards = draw_team_starts(rng, self.n, self.m, self.config)
            inv, grd = np.array(invaders).reshape(-1, 3), np.array(guards).reshape(-1, 3)
        else:
            inv, grd = self.region.draw_team(rng, self.n, self.m, self.config.capture_distance)
        self.inv, self.grd, *_ = self._backend.reset(inv, grd)
        self.status[:] = RUNNING
        self.finished[:] = 0
        self.steps = 0
        self._tables()

    def step(self, invader_headings: np.ndarray, guard_headings: np.ndarray) -> np.ndarray:
        """One period from the desired headings [rad]; the invaders' rewards (0 if not playing)."""
        p = self._p
        w_i, w_g = np.zeros(self.n), np.zeros(self.m)
        for i in range(self.n):
            w_i[i] = (
                steer(invader_headings[i], self.inv[i, 2], p.max_turn_rate, p.dt)
                if self.status[i] == RUNNING
                else np.nan
            )
        for g in range(self.m):
            w_g[g] = steer(guard_headings[g], self.grd[g, 2], p.max_turn_rate, p.dt)
        before_i, before_g = self.inv.copy(), self.grd.copy()
        playing = self.status == RUNNING
        self.inv, self.grd, *_ = self._backend.step(w_i, w_g, playing)
        self.steps += 1
        update_outcomes(self.inv, self.status, self.finished, self.grd,
                        self.steps, p)  # fmt: skip
        k, j = self.weights
        rewards = np.zeros(self.n)
        for i in np.flatnonzero(playing):
            g = self._against[i]
            rewards[i] = position_reward(
                before_i[i, 0], before_i[i, 1], before_g[g, 0], before_g[g, 1],
                self.inv[i, 0], self.inv[i, 1], self.grd[g, 0], self.grd[g, 1],
                p.territory_x, p.territory_y, k, j,
            )  # fmt: skip
        self._tables()
        return rewards

    def _tables(self) -> None:
        pair_tables(self.inv, self.status, self.grd, self._p, self._ws)
        for i in range(self.n):
            if self.status[i] == RUNNING:
                self._against[i] = constraining_guard(i, self.m, self._ws)

    def observe(self, kind: str, role: str, k: int) -> np.ndarray:
        """Player ``k`` of ``role``'s observation (see the module docstring)."""
        c = self.config
        if kind == "state":
            return self.state()
        if role == "invader":
            me, other = self.inv[k], self.grd[self._against[k]]
        else:
            me = self.grd[k]
            target = nearest_invader(k, self.grd, self.inv, self.n, self.status)
            other = self.inv[max(target, 0)]
        return np.array(
            state_inputs(me[0], me[1], other[0], other[1], c.territory_x, c.territory_y, D_LIMIT)
        )

    def state(self) -> np.ndarray:
        """Every pose, invaders then guards, positions clipped to the arena [units, rad]."""
        poses = np.concatenate([self.inv, self.grd]).copy()
        poses[:, :2] = np.clip(poses[:, :2], 0.0, self.config.arena)
        poses[:, 2] = [wrap_angle(v) for v in poses[:, 2]]
        return poses.ravel()

    def invader_info(self, i: int) -> dict[str, Any]:
        """Outcome (``running`` while it plays) and distance to T [units] of invader ``i``."""
        return {
            "outcome": OUTCOME_NAMES[int(self.status[i])],
            "payoff": float(payoff(self.inv[i, 0], self.inv[i, 1], self._p)),
        }

    def team_info(self) -> dict[str, Any]:
        """The team payoff so far [units] and how many reached."""
        return {
            "team_payoff": float(np.mean([self.invader_info(i)["payoff"] for i in range(self.n)])),
            "reached": int(np.sum(self.status == REACHED)),
            "steps": self.steps,
        }
