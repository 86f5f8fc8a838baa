"""Named training settings, and the seeds each one was chosen on.

A preset is a :class:`~learning.train.config.TrainingConfig` with a name. A preset other than the
paper's was chosen by a search, and a search looks at some random draws: the root seeds of
the training runs (``territory train --seed``) or the seeds of the online sessions
(``territory online --seed``) it compared. A figure measured on those draws would be tuned to
itself, so every figure this project reports comes from :data:`EVALUATION_SEEDS`, which no
search ever used (:func:`check_held_out` says when a seed is not held out, and a test checks
the declarations are disjoint). :data:`TUNING` declares, in this one place, the seeds of every
search and the command that re-runs it (``territory tune --space NAME``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from learning.facl import ACSchedule, FACLConfig
from learning.fql import FQLConfig, LearningSchedule
from learning.train.config import TrainingConfig
from learning.train.guard import GUARD_FACL, GuardTrainingConfig
from sim.core.starts import ARENA_REGION
from sim.util.validate import check_choice


def _tuned_fql() -> TrainingConfig:
    # A search over decay rates, epochs, training regions, defuzzification and K (about 100
    # training runs on seed 0, the best re-run on seeds 1 and 2; `territory tune --space
    # tuned-fql` runs it again). A larger K/J moves the myopic heading the learner converges
    # to towards the NE heading (tests/learning/test_myopic_blend.py); a larger,
    # faster-decaying learning rate and a short discount horizon settle the rules before
    # exploration ends.
    schedule = LearningSchedule(
        alpha0=0.4, alpha_decay=0.99, gamma0=0.3, gamma_decay=0.8, epsilon0=0.3, epsilon_decay=0.99
    )
    return TrainingConfig(preset="tuned-fql", fql=FQLConfig(schedule=schedule, reward_k=2.5))


def _improved_arena() -> TrainingConfig:
    # territory tune --space facl-arena --grid --runs 1 --starts 100: 8 schedules from the
    # whole arena on seeds 44-46, judged from 100 arena starts of each seed (the order of their
    # regret to NE); three times the epochs with a slower decay (0.998 a game) and a larger
    # actor step size did best.
    schedule = ACSchedule(actor_rate0=0.1, actor_decay=0.998, critic_decay=0.998, sigma_decay=0.998)
    return TrainingConfig(
        preset="improved-arena",
        learner="facl",
        epochs=1200,
        facl=replace(FACLConfig(), schedule=schedule),
        region=ARENA_REGION,
    )


def _anywhere() -> TrainingConfig:
    # territory tune --space facl-anywhere --grid --runs 1 --starts 100: the actor-critic from
    # a zero actor (every rule heading 0: no analytic strategy) on inputs that look at M*, its
    # output the circular mean (from a zero actor the rules learn headings on both sides of pi,
    # and their arithmetic mean points nowhere); 8 schedules on seeds 47-49 (a probe on seed 71
    # chose the inputs, the output and the start). The larger exploration and 10,000 epochs at
    # a decay of 0.9997 a game did best.
    schedule = ACSchedule(
        actor_rate0=0.3, actor_decay=0.9997, critic_decay=0.9997, sigma0=1.0, sigma_decay=0.9997
    )
    facl = replace(
        FACLConfig(), schedule=schedule, inputs="radius-aware", defuzz="circular", init="zero"
    )
    return TrainingConfig(
        preset="anywhere", learner="facl", epochs=10000, facl=facl, region=ARENA_REGION
    )


def _anywhere_prior() -> TrainingConfig:
    # territory tune --space facl-anywhere-prior --grid --runs 1 --starts 100: the
    # actor-critic on inputs aimed at M* whose actor starts at the input's own angle, so that
    # before learning it plays ne-r, decided every 0.5 s (an analytic prior; the arithmetic
    # output interpolates the angle exactly); 8 schedules on seeds 54-56, by the mean payoff
    # from arena starts of that seed: the larger step and exploration over 1,000 epochs did
    # best (4.3957 against 4.42-4.46 for the others).
    schedule = ACSchedule(
        actor_rate0=0.1, actor_decay=0.997, critic_decay=0.997, sigma0=0.3, sigma_decay=0.997
    )
    facl = replace(FACLConfig(), schedule=schedule, inputs="radius-aware")
    return TrainingConfig(
        preset="anywhere-prior", learner="facl", epochs=1000, facl=facl, region=ARENA_REGION
    )


PRESETS: dict[str, Callable[[], TrainingConfig]] = {
    "paper": lambda: TrainingConfig(preset="paper"),
    "tuned-fql": _tuned_fql,
    # The actor-critic's defaults are its tuned settings (learning.facl).
    "improved": lambda: TrainingConfig(preset="improved", learner="facl"),
    "improved-arena": _improved_arena,
    "anywhere": _anywhere,
    "anywhere-prior": _anywhere_prior,
}
"""Named training settings: ``paper`` is the paper's FQL; ``tuned-fql`` the best FQL schedule
found; ``improved`` the actor-critic, the closest to NE; ``improved-arena`` the actor-critic
trained from anywhere in the arena (docs/rules.md §7); ``anywhere`` the actor-critic
from a zero actor on inputs aimed at ``M*`` (docs/rules.md §3b), trained from the arena;
``anywhere-prior`` the same inputs with an actor that starts as ``ne-r`` (an analytic
prior)."""
LEARNER_PRESETS = {"fql": "paper", "facl": "improved"}
"""The preset that holds each learner's default settings."""


def _improved_guard() -> GuardTrainingConfig:
    # territory tune --space facl-guard --grid --runs 1: 27 schedules on seeds 41-43; the slow
    # decay (0.999 a game for step sizes and exploration) keeps the guard exploring while the
    # invader's line changes.
    schedule = ACSchedule(
        actor_rate0=0.04, actor_decay=0.999, critic_decay=0.999, sigma0=0.6, sigma_decay=0.999
    )
    return GuardTrainingConfig(
        learner="facl", facl=replace(GUARD_FACL, schedule=schedule), preset="improved"
    )


def _anywhere_prior_guard() -> GuardTrainingConfig:
    # territory tune --space facl-guard-prior --grid --runs 1 --starts 100: 16 schedules on
    # seeds 51-53, by the shortfall to optimal-r against ne and ne-r from arena starts of
    # that seed. The frame makes a zero actor the optimal-r guard (an analytic prior); every
    # schedule stayed within 0.01 of it, the smaller steps and exploration closest (-0.0002).
    schedule = ACSchedule(
        actor_rate0=0.01, actor_decay=0.995, critic_decay=0.995, sigma0=0.1, sigma_decay=0.995
    )
    # With both sides learning (--learn both), the invader is the anywhere-prior invader:
    # both start as the radius-aware pair (ne-r against optimal-r), each from its own prior.
    return GuardTrainingConfig(
        learner="facl",
        facl=replace(GUARD_FACL, schedule=schedule),
        frame="radius-aware",
        invader_facl=_anywhere_prior().facl,
        region=ARENA_REGION,
        preset="anywhere-prior",
    )


def _anywhere_guard() -> GuardTrainingConfig:
    # territory tune --space facl-guard-anywhere --grid --runs 1 --starts 100: a global frame
    # from a zero actor (every rule heading 0: no analytic strategy) on an angle input aimed
    # at M*, its output the circular mean (the anywhere invader's reasons); 17 schedules on
    # seeds 57-59, by the shortfall to optimal-r against ne and ne-r from arena starts of that
    # seed (a probe on seed 72 chose the frame, the inputs and the length: 20,000 epochs
    # reached 4.39 against ne where optimal-r scores 4.72, 100,000 4.67). 100,000 epochs at a
    # decay of 0.99995 a game with the wide exploration did best (0.0511; 0.0519-0.0707 for
    # the next five).
    schedule = ACSchedule(
        actor_rate0=0.1, actor_decay=0.99995, critic_decay=0.99995, sigma0=1.5,
        sigma_decay=0.99995,
    )  # fmt: skip
    facl = replace(
        GUARD_FACL, schedule=schedule, inputs="radius-aware", defuzz="circular", init="zero"
    )
    return GuardTrainingConfig(
        learner="facl",
        epochs=100_000,
        facl=facl,
        frame="global",
        invader_facl=_stretched(_anywhere(), 100_000).facl,
        region=ARENA_REGION,
        preset="anywhere",
    )


def _stretched(config: TrainingConfig, epochs: int) -> TrainingConfig:
    """``config`` with its actor-critic decays stretched to reach their end at ``epochs``."""
    s = config.facl.schedule
    power = config.epochs / epochs
    schedule = replace(
        s,
        actor_decay=s.actor_decay**power,
        critic_decay=s.critic_decay**power,
        sigma_decay=s.sigma_decay**power,
    )
    return replace(config, epochs=epochs, facl=replace(config.facl, schedule=schedule))


GUARD_PRESETS: dict[str, Callable[[], GuardTrainingConfig]] = {
    "paper": lambda: GuardTrainingConfig(preset="paper"),
    "improved": _improved_guard,
    "anywhere": _anywhere_guard,
    "anywhere-prior": _anywhere_prior_guard,
}
"""A learning guard's settings (``territory train --learn guard``): ``paper`` is FQL with the
paper's schedule from the guard's side; ``improved`` the actor-critic guard's own schedule
(decisions held 1 s, slowly decaying exploration); ``anywhere`` the actor-critic guard from a
zero actor of global headings on an angle input aimed at ``M*``, trained from the whole arena
(with ``--learn both`` against the ``anywhere`` invader, its decays stretched to the guard's
epochs); ``anywhere-prior`` the actor-critic guard
in the radius-aware frame (a zero actor plays optimal-r: an analytic prior), trained from the
whole arena."""


def guard_preset(name: str, **overrides: Any) -> GuardTrainingConfig:
    """The named guard preset with some fields replaced (``invader``, ``runs``, ...)."""
    check_choice("preset", name, GUARD_PRESETS)
    return replace(GUARD_PRESETS[name](), **overrides)


def preset(name: str, **overrides: Any) -> TrainingConfig:
    """The named preset with some fields replaced (``guard``, ``runs``, ``epochs``, ...)."""
    check_choice("preset", name, PRESETS)
    base = PRESETS[name]()
    fql_overrides = {k: overrides.pop(k) for k in ("defuzz",) if k in overrides}
    if fql_overrides:
        overrides["fql"] = replace(base.fql, **fql_overrides)
    return replace(base, **overrides)


@dataclass(frozen=True)
class Tuning:
    """How a setting was chosen: the draws its search looked at, and how to re-run it."""

    seeds: tuple[int, ...]
    """Seeds the search compared settings on (see :attr:`kind`); none for an untuned one."""
    kind: str
    """``training``: root seeds of training runs; ``session``: seeds of online sessions."""
    search: str
    """The command that re-runs the search (empty: nothing was searched)."""
    what: str
    """What was chosen and how, in a sentence."""


TUNING: dict[str, Tuning] = {
    "paper": Tuning((), "training", "", "the paper's own settings; nothing was tuned"),
    "tuned-fql": Tuning(
        (0, 1, 2),
        "training",
        "territory tune --space tuned-fql",
        "FQL decays, K and the training region: a search on seed 0, the best re-run on 1 and 2",
    ),
    "improved": Tuning(
        (11, 12, 13, *range(21, 31)),
        "training",
        "territory tune --space facl",
        "the actor-critic's step sizes, exploration and traces on seeds 11-13; its critic's "
        "heading sets then compared on seeds 21-30",
    ),
    "improved-online": Tuning(
        (61, 62, 63, 64, 65),
        "session",
        "territory tune --space facl-online",
        "the actor-critic's online exploration decay (0.995, 0.97, 0.95 a game) over physics "
        "sessions of seeds 61-65",
    ),
    "improved-arena": Tuning(
        (44, 45, 46),
        "training",
        "territory tune --space facl-arena --grid --runs 1 --starts 100",
        "the actor-critic's epochs, decay and actor step size from the whole arena (8 "
        "schedules, one run per seed 44-46, by the regret to NE from arena starts of that seed)",
    ),
    "anywhere": Tuning(
        (47, 48, 49, 71),
        "training",
        "territory tune --space facl-anywhere --grid --runs 1 --starts 100",
        "the aimed-input actor-critic's step size, exploration, epochs and decay (8 schedules, "
        "one run per seed 47-49, by the mean payoff from arena starts of that seed); a probe on "
        "seed 71 chose its inputs, output and zero start",
    ),
    "improved-guard": Tuning(
        (41, 42, 43),
        "training",
        "territory tune --space facl-guard --grid --runs 1",
        "the actor-critic guard's step size, exploration and its decay (27 schedules, one "
        "run per seed 41-43, against the NE invader)",
    ),
    "anywhere-prior": Tuning(
        (54, 55, 56),
        "training",
        "territory tune --space facl-anywhere-prior --grid --runs 1 --starts 100",
        "the ne-r-prior actor-critic's step size, exploration, epochs and decay (8 schedules, "
        "one run per seed 54-56, by the mean payoff from arena starts of that seed)",
    ),
    "anywhere-guard": Tuning(
        (57, 58, 59, 72),
        "training",
        "territory tune --space facl-guard-anywhere --grid --runs 1 --starts 100",
        "the aimed-input, global-frame actor-critic guard's step size, exploration and decay "
        "(one run per seed 57-59, by the shortfall to optimal-r against ne and ne-r from arena "
        "starts of that seed); a probe on seed 72 chose its frame, inputs and length",
    ),
    "anywhere-prior-guard": Tuning(
        (51, 52, 53),
        "training",
        "territory tune --space facl-guard-prior --grid --runs 1 --starts 100",
        "the radius-aware-frame actor-critic guard's step size, exploration, epochs and decay "
        "(16 schedules, one run per seed 51-53, by the shortfall to optimal-r against ne and "
        "ne-r from arena starts of that seed)",
    ),
}
"""Every setting chosen by a search: the seeds it was chosen on."""

EVALUATION_SEEDS: tuple[int, ...] = tuple(range(100, 110))
"""Root seeds every reported figure comes from (``territory reproduce`` uses the first); no
search used them, and none may: searches stay below 100."""
EVALUATION_SEED = EVALUATION_SEEDS[0]
"""The default seed of ``territory reproduce``."""


def tuning_seeds(kind: str) -> set[int]:
    """Every seed of that kind (``training`` or ``session``) some search looked at."""
    check_choice("kind", kind, ("training", "session"))
    return {s for t in TUNING.values() if t.kind == kind for s in t.seeds}


def check_held_out(seed: int, names: tuple[str, ...] = tuple(TUNING)) -> list[str]:
    """The settings among ``names`` that were tuned on training seed ``seed`` (empty: held out)."""
    return [n for n in names if TUNING[n].kind == "training" and seed in TUNING[n].seeds]
