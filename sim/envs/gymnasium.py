"""The game as a Gymnasium environment for the invader, on either backend.

Single-invader: one invader against one guard. The team game (docs/rules.md §6) has a
multi-agent interface only, the PettingZoo env of :mod:`sim.envs.pettingzoo` with ``teams="NvM"``.

``GuardingTerritory-v0`` (registered on import) is one game per episode: the invader is the
agent, the guard (``optimal`` or ``irrational``, docs/rules.md §2) is part of the environment. One
:meth:`~GuardingTerritoryEnv.step` is one control period (``config.dt``, 10 ms): the action is
a desired global heading, which the shared steering rule (:func:`sim.core.kinematics.steer`) turns
into a turn-rate command, exactly as every policy of the project does.

- **Observation** (float64 :class:`~gymnasium.spaces.Box`): ``"fuzzy"`` (default), the paper's
  inputs ``(theta [rad] in [0, 2 pi], d1 [units], d2 [units])`` with ``d1, d2`` clipped to
  ``[-20, 20]`` (docs/rules.md §3); or ``"state"``, both poses ``[ix, iy, iphi, gx, gy, gphi]``
  [units, rad] with headings wrapped into ``(-pi, pi]``. float64, not float32, so a learner
  sees the very numbers the native training loop computes (``scripts/examples/train_fql_gym.py``).
  On the physics backend the observation is what the tracker reports, as on the robots.
  ``dtype="float32"`` gives the same observation as float32 (the type deep RL libraries
  expect; the float64 value rounded to the nearest float32).
- **Action**: ``"discrete"`` (default), ``Discrete(8)`` indexing the paper's headings
  :data:`sim.core.inputs.HEADINGS`; or ``"continuous"``, a heading [rad] as a float64
  ``Box(-pi, pi, (1,))`` (any finite value is accepted: the steering rule wraps it).
  ``action_scale="unit"`` (continuous only) makes it a float32 ``Box(-1, 1, (1,))`` mapped
  linearly onto the headings: ``a`` stands for ``pi a`` [rad] (``-1`` and ``1`` both point
  along ``-x``; values outside are accepted and wrap the same way).
- **Held decisions**: ``hold=K`` (default 1) holds each action ``K`` control periods, the
  semi-Markov step: one :meth:`~GuardingTerritoryEnv.step` then advances up to ``K`` periods
  (fewer when the game ends first), the fixed guard still choosing its heading every period,
  and its reward is the sum of the periods' rewards. ``info["steps"]`` counts control periods.
- **Reward**: paper eq. (12), ``K (d_IT(t) - d_IT(t+1)) - J (d_IG(t) - d_IG(t+1))`` [units],
  from the poses the invader sees (as :class:`learning.fql.FQLInvader` learns online).
- ``terminated`` on capture or reaching, ``truncated`` at ``config.time_limit`` (the rules are
  checked on the true poses after every step, docs/rules.md §1); ``info`` holds ``outcome``,
  ``payoff`` (paper eq. 1, the invader-territory distance [units], final once the episode
  ends), ``steps`` and ``time_s``.
- **Starts**: the paper's test starts by default; ``start="random"`` draws them from the
  paper's training region (:class:`sim.core.starts.TrainingRegion`). Per episode,
  ``reset(options={"start": "fixed" | "random", "invader_start": (x, y[, phi]),
  "guard_start": (x, y[, phi])})`` overrides them; other option keys are ignored.
- **Randomness**: ``reset(seed=...)`` seeds the one generator (``self.np_random``) that
  everything draws from: random starts, then the physics backend's start jitter and tracker
  noise. The kinematic backend itself is deterministic.
- **Rendering** (:mod:`sim.envs.view`): ``"rgb_array"`` gives a top-down
  ``(render_size, render_size, 3)`` uint8 image (PyBullet's TinyRenderer, no display needed);
  ``"human"`` opens the PyBullet GUI (physics) or a matplotlib window (kinematic) and raises
  :class:`sim.envs.view.DisplayError` at construction when there is no display.

The two-player version is :mod:`sim.envs.pettingzoo`. Both are built on :class:`Match`, the game
without any RL library in it.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from sim.core.backend import Observation
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.geometry import wrap_angle
from sim.core.inputs import D_LIMIT, HEADINGS, position_reward, state_inputs
from sim.core.kinematics import steer
from sim.core.policies import GUARDS, GameState, guard_heading
from sim.core.rules import (
    OUTCOME_NAMES,
    RUNNING,
    TIMEOUT,
    check_starts,
    outcome_after_step,
    payoff,
)
from sim.core.starts import TrainingRegion
from sim.envs.view import PlotWindow, require_display
from sim.physics.params import PhysicsParams
from sim.physics.view import TopDownView
from sim.registry import make_backend
from sim.util.validate import ConfigError, check_choice, check_int, check_number, optional_module

gym = optional_module("gymnasium", "sim.envs.gymnasium", "gym")
spaces = optional_module("gymnasium.spaces", "sim.envs.gymnasium", "gym")

ENV_ID = "GuardingTerritory-v0"
"""Gymnasium id of :class:`GuardingTerritoryEnv`."""
OBSERVATIONS = ("fuzzy", "state")
"""Observation kinds: the paper's inputs (theta, d1, d2) or both poses."""
ACTION_KINDS = ("discrete", "continuous")
"""Action kinds: an index into the 8 headings of :data:`HEADINGS` or a heading [rad]."""
ACTION_SCALES = ("heading", "unit")
"""Continuous action scales: a heading [rad] in ``[-pi, pi]``, or ``a`` in ``[-1, 1]`` for
the heading ``pi a``."""
DTYPES = ("float64", "float32")
"""Observation dtypes: the numbers the native loop computes, or those rounded to float32."""
STARTS = ("fixed", "random")
"""Start kinds: the given (default: the paper's test) poses or the paper's training region."""
ROLES = ("invader", "guard")
"""The two players."""
RENDER_MODES = ("rgb_array", "human")
"""Supported render modes."""


# -- observations and actions ----------------------------------------------------------------


def observation_space(
    kind: str, config: GameConfig, dtype: str = "float64", players: int = 2
) -> spaces.Box:
    """The Box of an observation kind (the same for every role), of ``dtype``.

    ``state`` holds the poses of ``players`` players (2 in the two-player game, ``N + M`` in a
    team game).
    """
    if check_choice("observation", kind, OBSERVATIONS) == "fuzzy":
        low = np.array([0.0, -D_LIMIT, -D_LIMIT])
        high = np.array([2.0 * math.pi, D_LIMIT, D_LIMIT])
    else:
        a, pi = config.arena, math.pi
        low = np.tile([0.0, 0.0, -pi], players)
        high = np.tile([a, a, pi], players)
    kind_of = np.dtype(check_choice("dtype", dtype, DTYPES)).type
    return spaces.Box(low.astype(kind_of), high.astype(kind_of), dtype=kind_of)


def observe(kind: str, seen: GameState, config: GameConfig, role: str = "invader") -> np.ndarray:
    """A player's observation of the state it sees (a new float64 array).

    ``fuzzy``: the paper's ``(theta, d1, d2)`` from the player's side: the bearing from the
    player to the territory in ``[0, 2 pi)`` and the opponent's offset from the player, clipped
    to ``[-20, 20]`` units (for the invader exactly docs/rules.md §3). ``state``: both poses in
    the fixed order invader, guard, headings wrapped into ``(-pi, pi]``; positions are clipped to
    the arena (only tracker noise could leave it, and the robots' centres never get that close).
    """
    i, g = seen
    if kind == "fuzzy":
        me, other = (i, g) if role == "invader" else (g, i)
        return np.array(
            state_inputs(
                me.x, me.y, other.x, other.y, config.territory_x, config.territory_y, D_LIMIT
            ),
            dtype=np.float64,
        )
    a = config.arena
    return np.array(
        [
            min(max(i.x, 0.0), a),
            min(max(i.y, 0.0), a),
            wrap_angle(i.phi),
            min(max(g.x, 0.0), a),
            min(max(g.y, 0.0), a),
            wrap_angle(g.phi),
        ],
        dtype=np.float64,
    )


def action_space(kind: str, scale: str = "heading") -> spaces.Space:
    """The action space of an action kind and scale.

    ``Discrete(8)`` (the paper's headings), a float64 heading ``Box(-pi, pi, (1,))`` [rad], or
    (``scale="unit"``) a float32 ``Box(-1, 1, (1,))`` standing for the heading ``pi a`` [rad].
    """
    if check_action_scale(kind, scale) == "unit":
        return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    if kind == "discrete":
        return spaces.Discrete(len(HEADINGS))
    return spaces.Box(-math.pi, math.pi, shape=(1,), dtype=np.float64)


def check_action_scale(kind: str, scale: str) -> str:
    """``scale`` if it suits the action kind: ``unit`` is a continuous action's only."""
    check_choice("action", kind, ACTION_KINDS)
    check_choice("action_scale", scale, ACTION_SCALES)
    if scale == "unit" and kind != "continuous":
        raise ConfigError("action_scale: 'unit' needs action='continuous', got action='discrete'")
    return scale


def check_hold(hold: Any, config: GameConfig) -> int:
    """``hold`` if it is a whole number of control periods in ``[1, periods of a game]``."""
    return check_int("hold", hold, 1, max(1, round(config.time_limit / config.dt)))


def heading_of(kind: str, action: Any, scale: str = "heading") -> float:
    """The desired global heading [rad] an action stands for (``unit``: ``pi a``)."""
    if kind == "discrete":
        # An index, exactly: 3.7, "3" and True are mistakes, not headings.
        whole = isinstance(action, (int, np.integer)) and not isinstance(action, (bool, np.bool_))
        if isinstance(action, np.ndarray) and action.ndim == 0 and action.dtype.kind in "iu":
            action, whole = action.item(), True
        index = int(action) if whole else -1
        if not 0 <= index < len(HEADINGS):
            raise ValueError(f"action: must be an index in [0, {len(HEADINGS)}), got {action!r}")
        return HEADINGS[index]
    values = np.asarray(action, dtype=np.float64).reshape(-1)
    if values.size != 1 or not math.isfinite(values[0]):
        what = "value in [-1, 1]" if scale == "unit" else "heading [rad]"
        raise ValueError(f"action: must be one finite {what}, got {action!r}")
    return math.pi * float(values[0]) if scale == "unit" else float(values[0])


def unit_action(heading: float) -> np.ndarray:
    """The ``unit`` action standing for a heading [rad]: ``wrap(heading) / pi`` as float32."""
    return np.array([wrap_angle(heading) / math.pi], dtype=np.float32)


# -- the game, without any RL library ---------------------------------------------------------


class Match:
    """One game at a time on a backend: starts, one control period from two headings, rules.

    Both players' commands come from the same observed (``seen``) state, the backend advances
    one period, the rules are checked on the true poses (docs/rules.md §1), the order of
    :func:`sim.core.game.play_game`. ``rng`` is bound at every :meth:`reset`, so the backend's
    draws (physics start jitter, tracker noise) come from the caller's current generator.
    """

    def __init__(
        self,
        backend: str = "kinematic",
        config: GameConfig | None = None,
        *,
        physics: PhysicsParams | None = None,
        robot_contact: str | None = None,
        gui: bool = False,
        region: TrainingRegion | None = None,
        invader_start: Sequence[float] = (*DEFAULT_INVADER_START, 0.0),
        guard_start: Sequence[float] = (*DEFAULT_GUARD_START, 0.0),
        start: str = "fixed",
        weights: tuple[float, float] = (2.0, 1.0),
    ) -> None:
        self.config = config or GameConfig()
        self.weights = _weights(*weights)
        """``(K, J)`` of eq. (12) [-]; the paper's 2 and 1."""
        self.backend_name = check_choice("backend", backend, ("kinematic", "physics"))
        if physics is not None:
            if not isinstance(physics, PhysicsParams):
                raise ConfigError(f"physics: must be a PhysicsParams, got {physics!r:.40}")
            if self.backend_name != "physics":
                raise ConfigError("physics: only with backend='physics'")
        if robot_contact is not None:
            if self.backend_name != "physics":
                raise ConfigError("robot_contact: only with backend='physics'")
            physics = replace(physics or PhysicsParams(), robot_contact=robot_contact)
        self.physics = physics
        self.region = region or TrainingRegion()
        self.starts = check_starts(self.config, invader_start, guard_start)
        self.start = check_choice("start", start, STARTS)
        self._p = self.config.kernel()
        # A placeholder generator: the real one is bound at every reset.
        self.backend = make_backend(
            backend, self.config, rng=np.random.default_rng(0), params=physics, gui=gui
        )
        self.obs: Observation | None = None
        self.steps = 0
        self.code = RUNNING

    @property
    def done(self) -> bool:
        """The game has ended (or not started)."""
        return self.obs is None or self.code != RUNNING

    def reset(
        self, rng: np.random.Generator, options: Mapping[str, Any] | None = None
    ) -> Observation:
        """Start a game; ``options`` as in the module docstring. Random starts draw first."""
        options = options or {}
        invader, guard = self.starts
        if check_choice("start", options.get("start", self.start), STARTS) == "random":
            invader, guard = self.region.draw(rng)
        invader, guard = check_starts(
            self.config, options.get("invader_start", invader), options.get("guard_start", guard)
        )
        self.backend.use_rng(rng)
        self.obs = self.backend.reset(invader, guard)
        self.steps = 0
        self.code = RUNNING
        return self.obs

    def guard_heading(self, strategy: int) -> float:
        """Desired heading [rad] of a fixed guard (a :data:`sim.core.policies.GUARDS` code)."""
        i, g = self._seen()
        return guard_heading(strategy, i.x, i.y, g.x, g.y, self._p)

    def step(self, invader_heading: float, guard_heading: float) -> tuple[Observation, float]:
        """Advance one control period towards the desired headings [rad].

        Returns the new observation and the invader's reward, eq. (12) with :attr:`weights`.
        """
        if self.done:
            raise RuntimeError("step: the game is over (or never started); call reset() first")
        p = self._p
        before = self._seen()
        w_i = steer(invader_heading, before.invader.phi, p.max_turn_rate, p.dt)
        w_g = steer(guard_heading, before.guard.phi, p.max_turn_rate, p.dt)
        self.obs = self.backend.step(w_i, w_g)
        self.steps += 1
        t = self.obs.truth
        self.code = outcome_after_step(
            t.invader.x, t.invader.y, t.guard.x, t.guard.y, self.steps, self.obs.contact, p
        )
        return self.obs, self.reward(before, self.obs.seen)

    def reward(self, before: GameState, after: GameState) -> float:
        """The invader's reward eq. (12) for a step from ``before`` to ``after`` [units]."""
        tx, ty = self.config.territory_x, self.config.territory_y
        (i0, g0), (i1, g1) = before, after
        k, j = self.weights
        return position_reward(i0.x, i0.y, g0.x, g0.y, i1.x, i1.y, g1.x, g1.y, tx, ty, k, j)

    @property
    def terminated(self) -> bool:
        """Captured or reached."""
        return self.code not in (RUNNING, TIMEOUT)

    @property
    def truncated(self) -> bool:
        """The time limit ran out (``timeout``)."""
        return self.code == TIMEOUT

    def info(self) -> dict[str, Any]:
        """``outcome``, ``payoff`` [units] (eq. 1, from the true pose), ``steps``, ``time_s``."""
        i = self._truth().invader
        return {
            "outcome": OUTCOME_NAMES[self.code],
            "payoff": float(payoff(i.x, i.y, self._p)),
            "steps": self.steps,
            "time_s": self.steps * self.config.dt,
        }

    def close(self) -> None:
        """Release the backend (idempotent)."""
        self.backend.close()
        self.obs = None

    def _seen(self) -> GameState:
        if self.obs is None:
            raise RuntimeError("the game has not started; call reset() first")
        return self.obs.seen

    def _truth(self) -> GameState:
        if self.obs is None:
            raise RuntimeError("the game has not started; call reset() first")
        return self.obs.truth

    def __getstate__(self) -> dict[str, Any]:
        if self.backend_name == "physics":
            raise TypeError("an environment on the physics backend cannot be pickled (PyBullet)")
        return self.__dict__.copy()


class Viewer:
    """The render modes of both environments (see :mod:`sim.envs.view`)."""

    def __init__(self, match: Match, mode: str | None, size: int) -> None:
        if mode is not None:
            check_choice("render_mode", mode, RENDER_MODES)
        if not isinstance(size, int) or size < 32:
            raise ConfigError(f"render_size: must be an integer >= 32 px, got {size!r}")
        self.mode = mode
        self.size = size
        self._match = match
        self._view: TopDownView | PlotWindow | None = None
        if mode == "human" and match.backend_name == "kinematic":
            self._view = PlotWindow(match.config)

    def render(self) -> np.ndarray | None:
        if self.mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        truth = self._match._truth()
        if self.mode == "rgb_array":
            if self._view is None:
                self._view = TopDownView(self._match.config, self._match.physics, self.size)
            return self._view.frame(truth)  # type: ignore[union-attr]
        if isinstance(self._view, PlotWindow):
            self._view.show(truth, self._match.steps * self._match.config.dt)
        return None  # the PyBullet GUI draws itself

    def close(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None

    def __getstate__(self) -> dict[str, Any]:
        # A window or a renderer's PyBullet client cannot be pickled; it is rebuilt on demand.
        if isinstance(self._view, PlotWindow):
            raise TypeError("an environment rendering to a window cannot be pickled")
        return {**self.__dict__, "_view": None}


def viewer(match: Match, render_mode: str | None, render_size: int) -> Viewer:
    """The match's :class:`Viewer`; the match is closed if the viewer cannot be made."""
    try:
        return Viewer(match, render_mode, render_size)
    except BaseException:
        match.close()  # a physics backend holds a PyBullet connection
        raise


def gui_wanted(backend: str, render_mode: str | None) -> bool:
    """Whether the backend opens the PyBullet GUI; raises DisplayError if it cannot."""
    # The PyBullet GUI aborts the process without a display: check first.
    if render_mode == "human" and backend == "physics":
        require_display("the PyBullet GUI")
        return True
    return False


# -- Gymnasium --------------------------------------------------------------------------------


class GuardingTerritoryEnv(gym.Env):
    """The invader's side of the game as a Gymnasium environment (see the module docstring).

    ``config`` the rules (``time_limit`` [s] replaces its time limit); ``physics`` a
    :class:`sim.physics.PhysicsParams` for the physics backend; ``robot_contact`` replaces
    its rule for the two chassis (``"pass"``, the default: capture is the centre-distance
    rule alone; ``"capture"``: a touch is capture); ``reward_k``/``reward_j`` the
    K and J of eq. (12); ``render_size`` the side of ``rgb_array`` frames [px];
    ``action_scale``, ``dtype`` and ``hold`` the options for deep RL libraries (module
    docstring: with ``action="continuous", action_scale="unit", dtype="float32"``
    Stable-Baselines3's ``check_env`` passes with no warnings).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 100}

    def __init__(
        self,
        *,
        backend: str = "kinematic",
        guard: str = "optimal",
        observation: str = "fuzzy",
        action: str = "discrete",
        action_scale: str = "heading",
        dtype: str = "float64",
        hold: int = 1,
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
        config = with_time_limit(config, time_limit)
        self.guard = check_choice("guard", guard, tuple(GUARDS))
        self.observation_kind = check_choice("observation", observation, OBSERVATIONS)
        self.action_kind = check_choice("action", action, ACTION_KINDS)
        self.action_scale = check_action_scale(action, action_scale)
        self.dtype = check_choice("dtype", dtype, DTYPES)
        self.hold = check_hold(hold, config)
        self.render_mode = render_mode
        self.match = Match(
            backend,
            config,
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
        self.observation_space = observation_space(observation, self.config, dtype)
        self.action_space = action_space(action, action_scale)
        # One frame per control period: the game's own clock.
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.config.dt)}
        self._viewer = viewer(self.match, render_mode, render_size)
        self._guard_code = GUARDS[guard]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self.match.reset(self.np_random, options)
        if self.render_mode == "human":
            self.render()
        return self._observe(obs.seen), self.match.info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        heading = heading_of(self.action_kind, action, self.action_scale)
        obs, r = self._period(heading)
        # The held periods after the first (none by default: then the step is the period's).
        for _ in range(self.hold - 1):
            if self.match.done:
                break
            obs, r_period = self._period(heading)
            r += r_period
        return (
            self._observe(obs.seen),
            r,
            self.match.terminated,
            self.match.truncated,
            self.match.info(),
        )

    def _period(self, heading: float) -> tuple[Observation, float]:
        obs, r = self.match.step(heading, self.match.guard_heading(self._guard_code))
        if self.render_mode == "human":
            self.render()
        return obs, r

    def _observe(self, seen: GameState) -> np.ndarray:
        return as_dtype(observe(self.observation_kind, seen, self.config), self.dtype)

    def render(self) -> np.ndarray | None:
        """A ``(render_size, render_size, 3)`` uint8 top-down image, or None (``human``)."""
        return self._viewer.render()

    def close(self) -> None:
        self._viewer.close()
        self.match.close()


def as_dtype(obs: np.ndarray, dtype: str) -> np.ndarray:
    """``obs`` (float64) as an observation of ``dtype``: itself, or rounded to float32."""
    return obs if dtype == "float64" else obs.astype(np.float32)


def single_env_options(options: Mapping[str, Any], env: str = ENV_ID) -> dict[str, Any]:
    """``options`` as :class:`GuardingTerritoryEnv` takes them, every keyword with its default.

    Envs that take the single env's options (the vector env, the PettingZoo env) read them
    here, so each keyword is declared once; a name the single env does not take is a
    :class:`ConfigError` naming ``env``.
    """
    params = inspect.signature(GuardingTerritoryEnv.__init__).parameters
    unknown = sorted(set(options) - set(params) - {"self"})
    if unknown:
        raise ConfigError(f"{unknown[0]}: not an option of {env}")
    return {name: options.get(name, p.default) for name, p in params.items() if name != "self"}


def with_time_limit(config: GameConfig | None, time_limit: float | None) -> GameConfig:
    """``config`` (default: the paper's) with its time limit [s] replaced when given."""
    config = config or GameConfig()
    return config if time_limit is None else replace(config, time_limit=time_limit)


def _weights(k: float, j: float) -> tuple[float, float]:
    for name, value in (("reward_k", k), ("reward_j", j)):
        check_number(name, value)
    return float(k), float(j)


if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="sim.envs.gymnasium:GuardingTerritoryEnv",
        vector_entry_point="sim.envs.gym_vector:make_vector_env",
    )
