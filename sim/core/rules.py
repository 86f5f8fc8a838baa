"""Legal starts, termination order and payoff (paper eq. 1)."""

from __future__ import annotations

import math

from sim.core.config import GameConfig
from sim.core.geometry import distance
from sim.core.policies import Pose
from sim.util.jit import register_jitable
from sim.util.validate import ConfigError

RUNNING = 0
CAPTURED = 1
REACHED = 2
TIMEOUT = 3
OUTCOME_NAMES = ("running", "captured", "reached", "timeout")
"""Outcome names by code."""


@register_jitable
def outcome_after_step(
    ix: float, iy: float, gx: float, gy: float, steps: int, contact: bool, p
) -> int:
    """Outcome code after ``steps`` control steps, from the true positions [units].

    Checked in this order: ``captured`` if the centres are within the capture distance (or
    the bodies touch, on the physics backend); else ``reached`` if the invader is within the
    territory radius; else ``timeout`` at the time limit; else ``running``. ``p`` is a
    :class:`sim.core.config.KernelParams`.
    """
    return outcome_given_capture(
        contact or distance(ix, iy, gx, gy) <= p.capture_distance, ix, iy, steps, p
    )


@register_jitable
def outcome_given_capture(captured: bool, ix: float, iy: float, steps: int, p) -> int:
    """Outcome code once capture is decided: the one termination order of both games.

    ``captured``, else ``reached`` if the invader at ``(ix, iy)`` [units] is within the
    territory radius, else ``timeout`` at the time limit, else ``running``.
    """
    if captured:
        return CAPTURED
    if distance(ix, iy, p.territory_x, p.territory_y) <= p.territory_radius:
        return REACHED
    if steps >= p.max_steps:
        return TIMEOUT
    return RUNNING


@register_jitable
def payoff(ix: float, iy: float, p) -> float:
    """Distance from the invader to the territory centre [units] (paper eq. 1)."""
    return distance(ix, iy, p.territory_x, p.territory_y)


def start_pose(name: str, value: object, config: GameConfig) -> Pose:
    """A start pose from ``(x, y)`` or ``(x, y, phi)`` [units, rad], finite, inside the arena.

    Raises :class:`ConfigError` naming ``name`` otherwise; a missing heading is 0.
    """
    try:
        values = [float(v) for v in value]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: must be (x, y) or (x, y, phi), got {value!r}") from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{name}: must be 2 or 3 finite numbers, got {value!r}")
    x, y = values[:2]
    if not (0.0 <= x <= config.arena and 0.0 <= y <= config.arena):
        raise ConfigError(
            f"{name}: ({x:g}, {y:g}) is outside the arena; allowed 0 <= x, y <= {config.arena:g}"
        )
    return Pose(x, y, values[2] if len(values) == 3 else 0.0)


def check_starts(
    config: GameConfig,
    invader: object,
    guard: object,
    names: tuple[str, str] = ("invader_start", "guard_start"),
) -> tuple[Pose, Pose]:
    """The two start poses of a legal game, or a :class:`ConfigError` naming the bad one.

    Both players inside the arena and more than the capture distance apart; the invader
    outside the territory. The guard may start anywhere else, on or inside the territory
    included: it guards it. ``names`` are what the messages call the two starts.
    """
    i = start_pose(names[0], invader, config)
    g = start_pose(names[1], guard, config)
    d = distance(i.x, i.y, config.territory_x, config.territory_y)
    if d <= config.territory_radius:
        raise ConfigError(
            f"{names[0]}: ({i.x:g}, {i.y:g}) is inside the territory; the distance to "
            f"({config.territory_x:g}, {config.territory_y:g}) must exceed "
            f"{config.territory_radius:g}"
        )
    d = distance(i.x, i.y, g.x, g.y)
    if d <= config.capture_distance:
        raise ConfigError(
            f"{names[1]}: the players start {d:g} apart, within the capture distance; "
            f"allowed distance > {config.capture_distance:g}"
        )
    return i, g
