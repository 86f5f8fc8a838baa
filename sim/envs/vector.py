"""Thousands of games per call: the batched team game for deep and multi-agent RL.

:func:`make_batch` builds a :class:`Batch` of ``B`` independent ``N``v``M`` games (``1v1``
included) on the kinematic model, stepped together by one compiled call per thread
(:mod:`sim.team.batch`). One side learns (``learn="invader"`` or ``"guard"``) against a fixed
strategy of the other, or both sides learn (``"both"``); every learning player is an *agent*,
the learning invaders first, then the learning guards.

- **Arrays, not dicts**: observations ``(B, A, D)`` (``float32`` by default), rewards,
  terminations and truncations ``(B, A)``; actions ``(B, A)`` (discrete: heading indices
  into the paper's eight headings; continuous: ``a`` in ``[-1, 1]`` standing for the heading
  ``pi a`` [rad], or a heading [rad] with ``action_scale="heading"``).
- **Observations and rewards** are those of the PettingZoo team env (:mod:`sim.envs.pettingzoo`):
  ``fuzzy`` ``(theta, d1, d2)`` (an invader's against its most constraining guard, a guard's
  against the nearest invader still playing) or ``state`` (every pose); eq. (12) for an
  invader, minus the mean of the playing invaders' rewards for every guard.
- **Episodes**: an invader is terminated when it is captured or reaches and truncated at the
  time limit; the guards terminate (or are truncated) when no invader plays. An invader that
  finished before the game ended keeps its last observation, is paid 0 and stays terminated;
  ``info["alive"]`` marks the agents whose step counted. A game that ends is started again at
  once (``autoreset="same_step"``): the step returns the new game's first observation and
  puts the final one in ``info["final_observation"]`` (rows of ``info["done"]``).
- **Starts**: ``training`` (the paper's training region), ``arena`` (anywhere under the start
  rules) or ``test`` (the fixed test starts), drawn per game from that game's own generator:
  ``seed=S`` gives game ``b`` the generator of ``numpy.random.default_rng(S + b)``, so game
  ``b`` is the game a single env reset with ``seed=S + b`` plays (Gymnasium's convention).
- ``hold=K`` holds each decision ``K`` control periods (fewer when the game ends first), the
  fixed side choosing every period; a reward is the sum over the periods the agent played.

Game ``b`` driven by the same actions gives the bits of the single envs (the PettingZoo env,
and for ``1v1`` with a fixed guard the Gymnasium env); the tests hold them equal.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from sim.core.config import GameConfig
from sim.core.inputs import HEADINGS
from sim.core.policies import FIXED_INVADERS, GUARDS
from sim.core.rules import check_starts
from sim.core.starts import ARENA_REGION, TrainingRegion
from sim.team.batch import (
    DISCRETE,
    HEADING,
    UNIT,
    BatchGames,
    BatchWorkspace,
    batch_start_compiled,
    batch_step_compiled,
    new_batch_workspace,
)
from sim.team.rules import (
    TeamConfig,
    check_team_starts,
    draw_team_starts,
    parse_teams,
    team_kind,
)
from sim.util.validate import ConfigError, check_choice, check_int, check_number

LEARN = ("invader", "guard", "both")
"""Who learns: the invaders, the guards or both sides."""
BATCH_STARTS = ("training", "arena", "test")
"""Start sets: the paper's training region, the whole arena, the fixed test starts."""
ACTIONS = ("discrete", "continuous")
"""Action kinds: an index into the eight headings, or a continuous heading."""
ACTION_SCALES = ("unit", "heading")
"""Continuous action scales: ``a`` in ``[-1, 1]`` for the heading ``pi a``, or [rad]."""
OBSERVATIONS = ("fuzzy", "state")
"""Observation kinds (those of the PettingZoo team env)."""
DTYPES = ("float32", "float64")
"""Observation dtypes."""
MAX_ENVS = 1 << 18
"""Most games in one batch (262,144) [-]."""
THREADED_FROM = 256
"""Fewest games a batch splits over threads [-]: below, one thread is faster."""
_HEADINGS = np.array(HEADINGS)


class Batch:
    """``B`` games stepped together (see the module docstring; build it with :func:`make_batch`).

    Not thread-safe: one caller steps it.
    """

    def __init__(
        self,
        num_envs: int,
        *,
        teams: str = "1v1",
        learn: str = "invader",
        invader: str = "ne",
        guard: str = "optimal",
        region: TrainingRegion | None = None,
        fixed_starts: tuple[np.ndarray, np.ndarray] | None = None,
        arena_teams: bool = False,
        seed: int | None = None,
        action: str = "discrete",
        action_scale: str = "unit",
        observation: str = "fuzzy",
        dtype: str = "float32",
        hold: int = 1,
        reward_k: float = 2.0,
        reward_j: float = 1.0,
        config: GameConfig | None = None,
        threads: int | None = None,
    ) -> None:
        self.num_envs = check_int("num_envs", num_envs, 1, MAX_ENVS)
        self.n, self.m = parse_teams(teams)
        self.teams = teams
        self.learn = check_choice("learn", learn, LEARN)
        self.learn_i = learn in ("invader", "both")
        self.learn_g = learn in ("guard", "both")
        self._invader_kind = team_kind("invader", invader, FIXED_INVADERS)
        self._guard_kind = team_kind("guard", guard, GUARDS)
        self.invader, self.guard = invader, guard
        self.action = check_choice("action", action, ACTIONS)
        self.action_scale = check_choice("action_scale", action_scale, ACTION_SCALES)
        self.observation = check_choice("observation", observation, OBSERVATIONS)
        self.dtype = np.dtype(check_choice("dtype", dtype, DTYPES))
        self.config = config or GameConfig()
        self.hold = check_int("hold", hold, 1, max(1, self.config.max_steps))
        self.weights = np.array(
            [check_number("reward_k", reward_k), check_number("reward_j", reward_j)], dtype=float
        )
        self.region = region
        self._arena_teams = arena_teams
        if fixed_starts is None:
            fixed_starts = TeamConfig(teams, game=self.config).start_arrays()
        self._fixed = fixed_starts
        self.agents = [f"invader_{i}" for i in range(self.n) if self.learn_i] + [
            f"guard_{g}" for g in range(self.m) if self.learn_g
        ]
        """The agents' names, in the order of the agent axis."""
        self.num_agents = len(self.agents)
        self.obs_size = 3 * (self.n + self.m) if observation == "state" else 3
        self._values = np.array(self.config.kernel(), dtype=np.float64)
        b, n, m = self.num_envs, self.n, self.m
        self.inv = np.zeros((b, n, 3))
        """Every game's invader poses ``float64[B, N, 3]`` [units, rad]."""
        self.grd = np.zeros((b, m, 3))
        """Every game's guard poses ``float64[B, M, 3]`` [units, rad]."""
        self.status = np.zeros((b, n), dtype=np.int64)
        """Each invader's outcome code (:mod:`sim.core.rules`), ``RUNNING`` while it plays."""
        self.finished = np.zeros((b, n), dtype=np.int64)
        self.steps = np.zeros(b, dtype=np.int64)
        """Control periods played by each game [-]."""
        self.over = np.zeros(b, dtype=np.bool_)
        self._against = np.zeros((b, n), dtype=np.int64)
        a = self.num_agents
        self._obs = np.zeros((b, a, self.obs_size), dtype=self.dtype)
        self._pay = np.zeros((b, n))
        self._batch = BatchGames(self.inv, self.grd, self.status, self.finished, self.steps,
                                 self._against, self.over, self._obs, self._pay)  # fmt: skip
        self._rewards = np.zeros((b, a))
        self._terminated = np.zeros((b, a), dtype=np.bool_)
        self._truncated = np.zeros((b, a), dtype=np.bool_)
        self._alive = np.zeros((b, a), dtype=np.bool_)
        self._action_kind = (
            DISCRETE if action == "discrete" else UNIT if action_scale == "unit" else HEADING
        )
        self._state = observation == "state"
        self._rngs: list[np.random.Generator] = []
        self._seed_games(seed)
        if threads is not None:
            check_int("threads", threads, 1, 64)
        workers = threads or min(os.cpu_count() or 1, 8)
        self._threads = workers if b >= THREADED_FROM else 1
        edges = np.linspace(0, b, self._threads + 1).round().astype(int)
        self._chunks = [(int(lo), int(hi)) for lo, hi in itertools.pairwise(edges)]
        self._ws: list[BatchWorkspace] = [new_batch_workspace() for _ in self._chunks]
        self._pool = ThreadPoolExecutor(self._threads) if self._threads > 1 else None
        self.started = False
        """Whether :meth:`reset` has run (a step before it is an error)."""

    # -- the episode loop -----------------------------------------------------------------

    def reset(self, seed: int | Sequence[int] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every game; ``seed`` reseeds them (an int ``S``: game ``b`` gets ``S + b``)."""
        if seed is not None:
            self._seed_games(seed)
        self.start(np.arange(self.num_envs))
        self.started = True
        return self._obs.copy(), self._info(np.zeros(self.num_envs, dtype=np.bool_))

    def start(self, games: np.ndarray, options: dict[str, Any] | None = None) -> None:
        """Start new games ``games`` (indices) from their own generators' next starts."""
        for b in games:
            self.inv[b], self.grd[b] = self._draw(int(b), options)
        self._start_compiled(games)

    def place(self, games: Sequence[int], invaders: Sequence, guards: Sequence) -> None:
        """Start games ``games`` from the given poses, not from their generators.

        ``invaders[k]`` / ``guards[k]``: the ``N`` / ``M`` poses ``(x, y, phi)`` [units, rad] of
        game ``games[k]``, checked by the start rules (a one-line error names the game). Before
        :meth:`reset`, ``games`` must hold every game.
        """
        idx = np.asarray(games, dtype=np.int64).reshape(-1)
        if len(invaders) != idx.size or len(guards) != idx.size:
            raise ConfigError(f"place: needs one start per game ({idx.size})")
        if idx.size and (idx.min() < 0 or idx.max() >= self.num_envs):
            raise ConfigError(f"games: indices must be in [0, {self.num_envs})")
        if not self.started and set(idx.tolist()) != set(range(self.num_envs)):
            raise ConfigError("games: before reset(), place must start every game")
        poses = []  # every start checked before any game moves: a bad one leaves all as they were
        for k, (inv, grd) in enumerate(zip(invaders, guards, strict=True)):
            names = (f"invaders[{k}]", f"guards[{k}]")
            team = check_team_starts(self.config, self.teams, tuple(inv), tuple(grd), names)
            poses.append(team)
        for b, (inv, grd) in zip(idx, poses, strict=True):
            self.inv[b] = np.array(inv, dtype=np.float64).reshape(-1, 3)
            self.grd[b] = np.array(grd, dtype=np.float64).reshape(-1, 3)
        self._start_compiled(idx)
        self.started = True

    def _start_compiled(self, games: np.ndarray) -> None:
        ws = self._ws[0].team
        batch_start_compiled(
            self._values, np.asarray(games, dtype=np.int64), self.learn_i, self.learn_g,
            self._state, self._batch, ws.pairs, ws.values, ws.column_invader, ws.target,
            ws.assign.floats, ws.assign.ints,
        )  # fmt: skip

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One decision of every game (see the module docstring); games that end start again.

        Returns ``(observations, rewards, terminated, truncated, info)``.
        """
        obs, rewards, terminated, truncated, alive = self.advance(actions)
        done = self.over.copy()
        info = self._info(done)
        info["alive"] = alive
        if done.any():
            info["final_observation"] = np.where(done[:, None, None], obs, 0).astype(self.dtype)
            games = np.flatnonzero(done)
            self.start(games)
            obs[games] = self._obs[games]
        return obs, rewards, terminated, truncated, info

    def advance(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One decision of every game still playing; no game is started again.

        Returns ``(observations, rewards, terminated, truncated, alive)``; the games that ended
        stay over (:attr:`over`) until :meth:`start` starts them.
        """
        if not self.started:
            raise RuntimeError("step: call reset() first")
        actions = self._checked(actions)
        ws = self._ws
        args = (
            self.learn_i, self.learn_g, self._invader_kind, self._guard_kind, self.hold,
            self.weights, self._action_kind, actions, self._state, self._batch, self._rewards,
            self._terminated, self._truncated, self._alive,
        )  # fmt: skip

        def run(k: int) -> None:
            lo, hi = self._chunks[k]
            w = ws[k]
            t = w.team
            batch_step_compiled(
                self._values, lo, hi, *args, t.pairs, t.values, t.column_invader, t.target,
                t.assign.floats, t.assign.ints, w.heads, w.before, w.played,
            )  # fmt: skip

        if self._pool is None:
            run(0)
        else:
            list(self._pool.map(run, range(len(self._chunks))))
        return (
            self._obs.copy(), self._rewards.copy(), self._terminated.copy(),
            self._truncated.copy(), self._alive.copy(),
        )  # fmt: skip

    def close(self) -> None:
        """Stop the worker threads (idempotent)."""
        if getattr(self, "_pool", None) is not None:
            self._pool.shutdown()
            self._pool = None

    def reseed(self, game: int, seed: int) -> None:
        """Give game ``game`` the generator ``numpy.random.default_rng(seed)``."""
        self._rngs[game] = np.random.default_rng(check_int("seed", seed, 0))

    # -- views ------------------------------------------------------------------------------

    def observations(self) -> np.ndarray:
        """Every agent's current observation ``[B, A, D]`` (a copy)."""
        return self._obs.copy()

    @property
    def payoffs(self) -> np.ndarray:
        """Each invader's distance to T [units] after the last step, ``float64[B, N]``."""
        return self._pay.copy()

    def team_payoffs(self) -> np.ndarray:
        """Each game's team payoff so far [units]: the mean over its invaders, ``[B]``."""
        return self._pay.mean(axis=1)

    # -- internals -------------------------------------------------------------------------

    def _seed_games(self, seed: int | Sequence[int] | None) -> None:
        b = self.num_envs
        if seed is None:
            roots = np.random.SeedSequence().spawn(b)
            self._rngs = [np.random.default_rng(s) for s in roots]
            return
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + k for k in range(b)]
        else:
            seeds = list(seed)
            if len(seeds) != b:
                raise ConfigError(f"seed: needs one seed per game ({b}), got {len(seeds)}")
        for s in seeds:
            check_int("seed", s, 0)
        self._rngs = [np.random.default_rng(s) for s in seeds]

    def _draw(self, b: int, options: dict[str, Any] | None) -> tuple[np.ndarray, np.ndarray]:
        rng = self._rngs[b]
        options = options or {}
        if self.n == self.m == 1:
            # The single envs' order: a random start draws first, then the options apply.
            if options.get("start", "random" if self.region is not None else "fixed") == "random":
                invader, guard = (self.region or TrainingRegion()).draw(rng)
            else:
                invader, guard = (tuple(self._fixed[0][0]), tuple(self._fixed[1][0]))
            invader = options.get("invader_start", invader)
            invader, guard = check_starts(self.config, invader, options.get("guard_start", guard))
            return np.array([invader]), np.array([guard])
        if self.region is None:
            return self._fixed[0].copy(), self._fixed[1].copy()
        if self._arena_teams:
            invaders, guards = draw_team_starts(rng, self.n, self.m, self.config)
            return np.array(invaders).reshape(-1, 3), np.array(guards).reshape(-1, 3)
        return self.region.draw_team(rng, self.n, self.m, self.config.capture_distance)

    def _checked(self, actions: Any) -> np.ndarray:
        """The actions as ``int64`` indices or ``float64`` values ``[B, A]``, or a ValueError."""
        a = np.asarray(actions)
        shape = (self.num_envs, self.num_agents)
        if self.action == "continuous" and a.shape == (*shape, 1):
            a = a[..., 0]
        if a.shape != shape:
            raise ValueError(f"actions: must have shape {shape}, got {a.shape}")
        if self.action == "discrete":
            if a.dtype.kind not in "iu":
                raise ValueError(f"actions: discrete actions must be integers, got {a.dtype}")
            if a.size and (a.min() < 0 or a.max() >= len(HEADINGS)):
                raise ValueError(f"actions: must be heading indices in [0, {len(HEADINGS)})")
            return a.astype(np.int64, copy=False)
        if a.dtype.kind != "f":
            raise ValueError(f"actions: continuous actions must be floats, got {a.dtype}")
        a = a.astype(np.float64, copy=False)
        if not np.isfinite(a).all():
            raise ValueError("actions: must be finite (NaN or infinite values given)")
        return a

    def _info(self, done: np.ndarray) -> dict[str, Any]:
        return {
            "done": done,
            "payoff": self._pay.copy(),
            "outcome": self.status.copy(),
            "steps": self.steps.copy(),
        }

    def __del__(self) -> None:
        self.close()


def make_batch(
    num_envs: int,
    teams: str = "1v1",
    learn: str = "invader",
    invader: str = "ne",
    guard: str = "optimal",
    starts: str = "training",
    seed: int | None = None,
    action: str = "continuous",
    hold: int = 1,
    **options: Any,
) -> Batch:
    """``num_envs`` games of ``teams`` stepped together (see :mod:`sim.envs.vector`).

    ``learn``: who learns (``invader``, ``guard`` or ``both``); the fixed side plays
    ``invader`` (``ne``, ``ne-r``, ``straight``) or ``guard`` (``optimal``, ``optimal-r``,
    ``irrational``). ``starts``: ``training``, ``arena`` or ``test``. ``action``:
    ``continuous`` (float32 ``a`` in ``[-1, 1]``, the heading ``pi a``) or ``discrete``.
    ``options``: ``observation``, ``dtype``, ``reward_k``, ``reward_j``, ``config``,
    ``threads``, ``action_scale``, as :class:`Batch` takes them.
    """
    kind = check_choice("starts", starts, BATCH_STARTS)
    region = {"training": TrainingRegion(), "arena": ARENA_REGION, "test": None}[kind]
    return Batch(
        num_envs, teams=teams, learn=learn, invader=invader, guard=guard, region=region,
        arena_teams=kind == "arena", seed=seed, action=action, hold=hold, **options,
    )  # fmt: skip
