"""The search spaces of ``territory tune``: what each search varies, and over which ranges.

A space names the parameters a search samples (each a range, some on a log scale), the
setting a trial's parameters make (:meth:`Space.build`: a training configuration, or the
actor-critic's online schedule), the shipped setting it re-derives (:meth:`Space.shipped`,
read from the preset itself, so it stays in step with :mod:`learning.presets`) and the seeds
it is tuned on (:data:`learning.presets.TUNING`). Every shipped value lies inside its range,
and every point of the ranges is a valid setting, so no trial is ever invalid.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from learning.experiments.online.config import ONLINE_AC_SCHEDULE
from learning.facl import ACSchedule, FACLConfig
from learning.fql import LearningSchedule
from learning.presets import TUNING, guard_preset, preset
from learning.train.config import TrainingConfig
from sim.util.validate import check_choice

KINDS = ("training", "online", "guard")
"""What a trial of a space runs: the invader's train-test training runs, online learning
sessions, or a learning guard's training runs."""


MAX_TRIALS = 100_000
"""Most trials one study may be asked for [-]."""
MAX_TUNE_SEED = 2**31 - 1
"""Largest sampler seed: worker ``i`` seeds its sampler with ``seed + i`` (numpy: < 2**32)."""
STORAGE_FILE = "tune.db"
"""The default storage: this SQLite file in ``out``."""


@dataclass(frozen=True)
class Param:
    """One searched parameter: a float in ``[low, high]``, sampled uniformly or log-uniformly."""

    name: str
    low: float
    high: float
    log: bool = False

    def contains(self, value: float) -> bool:
        """``value`` lies in the range (both ends included)."""
        return self.low <= value <= self.high


@dataclass(frozen=True)
class Space:
    """A named search space (see the module docstring)."""

    name: str
    """The space's name: ``territory tune --space NAME`` and the study's name in its storage."""
    preset: str
    """The key of :data:`learning.presets.TUNING` whose search this re-runs."""
    kind: str
    """``training`` (the objective trains tables) or ``online`` (it plays online sessions)."""
    learner: str
    """The learner tuned: ``fql`` or ``facl``."""
    params: tuple[Param, ...]
    """The searched parameters, in the order trials sample them."""
    seeds: tuple[int, ...]
    """The tuning seeds: root seeds of training runs, or seeds of online sessions."""
    build: Callable[[dict[str, float]], Any]
    """Parameters -> the setting: a :class:`TrainingConfig` (``training``), or the
    :class:`FACLConfig` of an online session (``online``)."""
    shipped: Callable[[], dict[str, float]]
    """The shipped setting's values of :attr:`params`, read from the preset."""
    what: str
    """What the space searches, in a sentence."""
    objective: str = "mean payoff [units]"
    """What a trial's value is (minimised), for the outputs."""
    grid: tuple[dict[str, float], ...] = ()
    """The points of the grid search that chose the shipped setting (``territory tune --grid``
    plays each once, in this order); a point's ``epochs``, where it has one, is its trial's
    epochs. Empty: the setting was chosen by the sampler's search."""
    reference: str = "optimal"
    """``guard`` spaces: the analytic guard a learned guard's shortfall is measured to."""
    invaders: tuple[str, ...] = ()
    """``guard`` spaces: the invaders the shortfall is averaged over (empty: the one the guard
    trains against)."""

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, KINDS)
        params = {p.name: p for p in self.params}
        for point in self.grid:  # a point off the space could not be a trial of it
            if set(point) - {"epochs"} != set(params):
                raise ValueError(f"{self.name}: grid point {point} does not name {self.names}")
            off = [n for n, p in params.items() if not p.contains(point[n])]
            if off:
                raise ValueError(f"{self.name}: grid point {point} outside the range of {off}")

    @property
    def grid_has_epochs(self) -> bool:
        """Whether some grid point carries its own epochs."""
        return any("epochs" in point for point in self.grid)

    def grid_epochs(self, params: dict[str, float]) -> int | None:
        """The epochs of the grid point ``params`` names, if that point carries its own."""
        for point in self.grid:
            if "epochs" in point and all(point[n] == params[n] for n in self.names):
                return int(point["epochs"])
        return None

    @property
    def names(self) -> tuple[str, ...]:
        """The parameters' names."""
        return tuple(p.name for p in self.params)


# -- tuned-fql: FQL's decays and K -----------------------------------------------------------

_FQL_SCHEDULE = ("alpha0", "alpha_decay", "gamma0", "gamma_decay", "epsilon0", "epsilon_decay")


def fql_config(params: dict[str, float]) -> TrainingConfig:
    """The ``tuned-fql`` preset with a trial's schedule and ``reward_k``."""
    base = preset("tuned-fql")
    schedule = LearningSchedule(**{k: float(params[k]) for k in _FQL_SCHEDULE})
    fql = replace(base.fql, schedule=schedule, reward_k=float(params["reward_k"]))
    return replace(base, fql=fql)


def _fql_shipped() -> dict[str, float]:
    fql = preset("tuned-fql").fql
    return {**{k: getattr(fql.schedule, k) for k in _FQL_SCHEDULE}, "reward_k": fql.reward_k}


# -- facl: the actor-critic's training settings ------------------------------------------------

_AC_SCHEDULE = ("actor_rate0", "critic_rate0", "sigma0", "sigma_decay")


def facl_config(params: dict[str, float]) -> TrainingConfig:
    """The ``improved`` preset with a trial's step sizes, exploration, traces and discount."""
    base = preset("improved")
    schedule = replace(base.facl.schedule, **{k: float(params[k]) for k in _AC_SCHEDULE})
    facl = replace(
        base.facl, schedule=schedule, lam=float(params["lam"]), gamma=float(params["gamma"])
    )
    return replace(base, facl=facl)


def _facl_shipped() -> dict[str, float]:
    facl = preset("improved").facl
    return {
        **{k: getattr(facl.schedule, k) for k in _AC_SCHEDULE},
        "lam": facl.lam,
        "gamma": facl.gamma,
    }


# -- facl-arena, facl-anywhere, facl-guard: schedules searched with one decay -----------------

_ONE_DECAY = ("actor_decay", "critic_decay", "sigma_decay")
"""The decays a one-decay space sets together: the step sizes and the exploration decay by the
same factor a game (``decay``), as the searches behind those presets set them."""


def _one_decay_schedule(schedule: ACSchedule, params: dict[str, float]) -> ACSchedule:
    """``schedule`` with a trial's ``decay`` for :data:`_ONE_DECAY` and its other fields."""
    fields = {k: float(v) for k, v in params.items() if k != "decay"}
    return replace(schedule, **fields, **dict.fromkeys(_ONE_DECAY, float(params["decay"])))


def _one_decay_values(schedule: ACSchedule, fields: tuple[str, ...], name: str) -> dict[str, float]:
    """The shipped ``schedule``'s values of ``fields`` and of its one ``decay``."""
    decays = {getattr(schedule, k) for k in _ONE_DECAY}
    if len(decays) != 1:  # the space has one decay: a preset with three would not rebuild
        raise ValueError(f"{name}: one decay for {', '.join(_ONE_DECAY)}, got {decays}")
    return {**{k: getattr(schedule, k) for k in fields}, "decay": decays.pop()}


@dataclass(frozen=True)
class OneDecay:
    """A preset whose actor-critic schedule a space searches with one decay (:data:`_ONE_DECAY`)."""

    base: Callable[[], Any]
    """The preset (a training or a guard training configuration)."""
    fields: tuple[str, ...]
    """The schedule's fields searched beside the decay."""
    name: str
    """The preset's name in errors."""

    def build(self, params: dict[str, float]) -> Any:
        """The preset with a trial's :attr:`fields` and one decay."""
        base = self.base()
        schedule = _one_decay_schedule(base.facl.schedule, params)
        return replace(base, facl=replace(base.facl, schedule=schedule))

    def shipped(self) -> dict[str, float]:
        """The preset's own values of :attr:`fields` and of its one decay."""
        return _one_decay_values(self.base().facl.schedule, self.fields, self.name)


ARENA = OneDecay(lambda: preset("improved-arena"), ("actor_rate0",), "improved-arena")
"""``improved-arena``: its actor step size and one decay."""
ANYWHERE = OneDecay(lambda: preset("anywhere"), ("actor_rate0", "sigma0"), "anywhere")
"""``anywhere``: its actor step size, exploration and one decay."""
ANYWHERE_PRIOR = OneDecay(
    lambda: preset("anywhere-prior"), ("actor_rate0", "sigma0"), "anywhere-prior"
)
"""``anywhere-prior``: its actor step size, exploration and one decay."""
GUARD = OneDecay(lambda: guard_preset("improved"), ("actor_rate0", "sigma0"), "improved guard")
"""The ``improved`` guard: its actor step size, exploration and one decay."""
guard_config = GUARD.build
GUARD_PRIOR = OneDecay(
    lambda: guard_preset("anywhere-prior"), ("actor_rate0", "sigma0"), "anywhere-prior guard"
)
"""The ``anywhere-prior`` guard: its actor step size, exploration and one decay."""
GUARD_ANYWHERE = OneDecay(
    lambda: guard_preset("anywhere"), ("actor_rate0", "sigma0"), "anywhere guard"
)
"""The ``anywhere`` guard: its actor step size, exploration and one decay."""


# -- facl-online: the actor-critic's online schedule -------------------------------------------

_ONLINE = ("sigma_decay", "actor_rate0", "critic_rate0")


def online_schedule(params: dict[str, float]) -> ACSchedule:
    """:data:`ONLINE_AC_SCHEDULE` with a trial's exploration decay and initial step sizes."""
    return replace(ONLINE_AC_SCHEDULE, **{k: float(params[k]) for k in _ONLINE})


def online_config(params: dict[str, float]) -> FACLConfig:
    """The actor-critic of an ``improved`` online session with a trial's schedule."""
    return replace(FACLConfig(), schedule=online_schedule(params))


def _online_shipped() -> dict[str, float]:
    return {k: getattr(ONLINE_AC_SCHEDULE, k) for k in _ONLINE}


SPACES: dict[str, Space] = {
    "tuned-fql": Space(
        name="tuned-fql",
        preset="tuned-fql",
        kind="training",
        learner="fql",
        params=(
            Param("alpha0", 0.05, 0.6, log=True),
            Param("alpha_decay", 0.95, 1.0),
            Param("gamma0", 0.0, 0.95),
            Param("gamma_decay", 0.7, 1.0),
            Param("epsilon0", 0.05, 0.5),
            Param("epsilon_decay", 0.95, 1.0),
            Param("reward_k", 1.0, 4.0),
        ),
        seeds=TUNING["tuned-fql"].seeds,
        build=fql_config,
        shipped=_fql_shipped,
        what="FQL's learning-rate, discount and exploration schedules (eq. 13) and K of eq. (12)",
    ),
    "facl": Space(
        name="facl",
        preset="improved",
        kind="training",
        learner="facl",
        params=(
            Param("actor_rate0", 0.01, 0.4, log=True),
            Param("critic_rate0", 0.1, 0.8, log=True),
            Param("sigma0", 0.3, 0.9),
            Param("sigma_decay", 0.98, 1.0),
            Param("lam", 0.0, 0.95),
            Param("gamma", 0.8, 0.99),
        ),
        # The first three of the preset's seeds (11-13): a trial stays short.
        seeds=TUNING["improved"].seeds[:3],
        build=facl_config,
        shipped=_facl_shipped,
        what="the actor-critic's initial step sizes, exploration and its decay, "
        "trace decay and discount",
    ),
    "facl-arena": Space(
        name="facl-arena",
        preset="improved-arena",
        kind="training",
        learner="facl",
        params=(
            Param("actor_rate0", 0.02, 0.3, log=True),
            Param("decay", 0.99, 0.9995),
        ),
        seeds=TUNING["improved-arena"].seeds,
        build=ARENA.build,
        shipped=ARENA.shipped,
        # The search that chose improved-arena: longer training with a slower decay, each at
        # two actor step sizes (8 schedules).
        grid=tuple(
            {"actor_rate0": actor, "decay": decay, "epochs": epochs}
            for epochs, decay in ((400, 0.995), (1200, 0.998), (2000, 0.999), (2000, 0.9995))
            for actor in (0.04, 0.1)
        ),
        what="the actor-critic's actor step size and the one decay of its step sizes and "
        "exploration, trained and judged from starts anywhere in the arena (each tuning seed's "
        "arena search starts, never the league's arena set)",
    ),
    "facl-anywhere": Space(
        name="facl-anywhere",
        preset="anywhere",
        kind="training",
        learner="facl",
        params=(
            Param("actor_rate0", 0.05, 1.0, log=True),
            Param("sigma0", 0.3, 1.5),
            Param("decay", 0.999, 0.99995),
        ),
        seeds=TUNING["anywhere"].seeds[:3],
        build=ANYWHERE.build,
        shipped=ANYWHERE.shipped,
        # The search that chose anywhere: two lengths of training, each with its decay, at two
        # actor step sizes and two explorations (8 schedules).
        grid=tuple(
            {"actor_rate0": actor, "sigma0": sigma0, "decay": decay, "epochs": epochs}
            for epochs, decay in ((10000, 0.9997), (30000, 0.9999))
            for actor in (0.3, 0.5)
            for sigma0 in (0.8, 1.0)
        ),
        what="the aimed-input actor-critic's actor step size, exploration and the one decay of "
        "its step sizes and exploration, from a zero actor, trained and judged from starts "
        "anywhere in the arena (each tuning seed's arena search starts)",
    ),
    "facl-anywhere-prior": Space(
        name="facl-anywhere-prior",
        preset="anywhere-prior",
        kind="training",
        learner="facl",
        params=(
            Param("actor_rate0", 0.002, 0.5, log=True),
            Param("sigma0", 0.05, 1.0),
            Param("decay", 0.99, 0.9999),
        ),
        seeds=TUNING["anywhere-prior"].seeds,
        build=ANYWHERE_PRIOR.build,
        shipped=ANYWHERE_PRIOR.shipped,
        # The search that chose anywhere-prior: two lengths of training with their decays, at
        # two actor step sizes and two explorations (8 schedules).
        grid=tuple(
            {"actor_rate0": actor, "sigma0": sigma0, "decay": decay, "epochs": epochs}
            for epochs, decay in ((1000, 0.997), (3000, 0.999))
            for actor in (0.02, 0.1)
            for sigma0 in (0.1, 0.3)
        ),
        what="the ne-r-prior actor-critic's (aimed inputs, its actor starting at the input's "
        "angle) actor step size, exploration and the one decay, trained and judged from "
        "starts anywhere in the arena (each tuning seed's arena search starts)",
    ),
    "facl-guard": Space(
        name="facl-guard",
        preset="improved-guard",
        kind="guard",
        learner="facl",
        params=(
            Param("actor_rate0", 0.01, 0.2, log=True),
            Param("sigma0", 0.3, 1.0),
            Param("decay", 0.99, 0.9999),
        ),
        seeds=TUNING["improved-guard"].seeds,
        build=GUARD.build,
        shipped=GUARD.shipped,
        # The search that chose the improved guard: 27 schedules.
        grid=tuple(
            {"actor_rate0": actor, "sigma0": sigma0, "decay": decay}
            for actor in (0.02, 0.04, 0.1)
            for sigma0 in (0.3, 0.6, 1.0)
            for decay in (0.995, 0.999, 0.9995)
        ),
        what="the actor-critic guard's actor step size, exploration and the one decay of its "
        "step sizes and exploration, trained against the NE invader",
        objective="shortfall to the optimal guard [units]",
    ),
    "facl-guard-prior": Space(
        name="facl-guard-prior",
        preset="anywhere-prior-guard",
        kind="guard",
        learner="facl",
        params=(
            Param("actor_rate0", 0.002, 0.2, log=True),
            Param("sigma0", 0.05, 1.0),
            Param("decay", 0.99, 0.9999),
        ),
        seeds=TUNING["anywhere-prior-guard"].seeds,
        build=GUARD_PRIOR.build,
        shipped=GUARD_PRIOR.shipped,
        # The search that chose the prior guard: small to larger actor steps at two
        # explorations, at two lengths of training with their decays (16 schedules).
        grid=tuple(
            {"actor_rate0": actor, "sigma0": sigma0, "decay": decay, "epochs": epochs}
            for epochs, decay in ((400, 0.995), (2000, 0.999))
            for actor in (0.005, 0.01, 0.02, 0.04)
            for sigma0 in (0.1, 0.3)
        ),
        what="the radius-aware-frame actor-critic guard's (its zero actor is optimal-r) actor "
        "step size, exploration and one decay, trained from the arena against the NE invader, "
        "judged against ne and ne-r from each tuning seed's arena search starts",
        objective="shortfall to optimal-r against ne and ne-r [units]",
        reference="optimal-r",
        invaders=("ne", "ne-r"),
    ),
    "facl-guard-anywhere": Space(
        name="facl-guard-anywhere",
        preset="anywhere-guard",
        kind="guard",
        learner="facl",
        params=(
            Param("actor_rate0", 0.01, 1.0, log=True),
            Param("sigma0", 0.1, 2.0),
            Param("decay", 0.999, 0.99999),
        ),
        seeds=TUNING["anywhere-guard"].seeds[:3],
        build=GUARD_ANYWHERE.build,
        shipped=GUARD_ANYWHERE.shipped,
        # The search that chose the anywhere guard: three actor steps at two explorations,
        # at two lengths of training with their decays (12 schedules); its best lay at the
        # edge (the smallest step, the longer training), so the grid then went on at 100,000
        # epochs to a smaller step and a larger exploration (5 schedules more).
        grid=tuple(
            {"actor_rate0": actor, "sigma0": sigma0, "decay": decay, "epochs": epochs}
            for epochs, decay in ((50_000, 0.9999), (100_000, 0.99995))
            for actor in (0.1, 0.3, 1.0)
            for sigma0 in (0.5, 1.0)
        )
        + tuple(
            {"actor_rate0": actor, "sigma0": sigma0, "decay": 0.99995, "epochs": 100_000}
            for actor, sigma0 in ((0.03, 0.5), (0.03, 1.0), (0.03, 1.5), (0.1, 1.5), (0.3, 1.5))
        ),
        what="the global-frame actor-critic guard's (a zero actor: no analytic strategy) "
        "actor step size, exploration and one decay, on an angle input aimed at M*, trained "
        "from the arena against the NE invader, judged against ne and ne-r from each tuning "
        "seed's arena search starts",
        objective="shortfall to optimal-r against ne and ne-r [units]",
        reference="optimal-r",
        invaders=("ne", "ne-r"),
    ),
    "facl-online": Space(
        name="facl-online",
        preset="improved-online",
        kind="online",
        learner="facl",
        params=(
            Param("sigma_decay", 0.9, 1.0),
            Param("actor_rate0", 0.01, 0.2, log=True),
            Param("critic_rate0", 0.1, 0.8, log=True),
        ),
        seeds=TUNING["improved-online"].seeds,
        build=online_config,
        shipped=_online_shipped,
        what="the actor-critic's online schedule: exploration decay per game and the "
        "initial step sizes",
    ),
}
"""The spaces of ``territory tune --space``."""
SHIPPED_PRESET = {
    "tuned-fql": "tuned-fql",
    "facl": "improved",
    "facl-arena": "improved-arena",
    "facl-anywhere": "anywhere",
    "facl-anywhere-prior": "anywhere-prior",
    "facl-guard": "improved (guard)",
    "facl-guard-anywhere": "anywhere (guard)",
    "facl-guard-prior": "anywhere-prior (guard)",
    "facl-online": "improved (online)",
}
"""The shipped setting each space re-derives, as the outputs name it."""
