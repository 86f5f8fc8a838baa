"""The game's one definition: arena, territory, capture, speeds, turn rates and time step.

Everything here is in the paper's **units** (docs/rules.md §1). The physics backend works in
metres and converts with :data:`METRES_PER_UNIT`, the paper's lab mapping of 30 units onto 8.3 m.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from sim.util.jit import register_jitable
from sim.util.validate import ConfigError

METRES_PER_UNIT: float = 8.3 / 30.0
"""Length of one game unit in the lab [m/unit] (30 units = 8.3 m, paper 7)."""

INVADER_SPEED_MPS: float = 0.35
"""The lab invader's forward speed [m/s] (paper eq. 14)."""

GUARD_SPEED_RATIO: float = 1.2
"""Guard speed over invader speed [-]: the guard is 20 % faster (paper 3, eq. 15)."""


class KernelParams(NamedTuple):
    """The game constants in the flat form the compiled loops take (built by GameConfig)."""

    arena: float
    territory_x: float
    territory_y: float
    territory_radius: float
    capture_distance: float
    invader_speed: float
    guard_speed: float
    max_turn_rate: float
    dt: float
    max_steps: int


@register_jitable
def kernel_params_from(values: np.ndarray) -> KernelParams:
    """Rebuild :class:`KernelParams` from ``np.array(params)``, inside compiled code.

    Per-step functions called from Python take the constants as one float array: numba
    checks every field of a tuple argument on each call, which costs more than the step.
    """
    v = values
    return KernelParams(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], int(v[9]))


@dataclass(frozen=True)
class GameConfig:
    """The rules of the game (docs/rules.md §1). Defaults are the paper's values."""

    arena: float = 30.0
    """Side of the square arena ``[0, arena]^2`` [units]."""
    territory_x: float = 20.0
    """Territory centre, x [units]."""
    territory_y: float = 15.0
    """Territory centre, y [units]."""
    territory_radius: float = 2.0
    """Territory radius; the invader reaches it at this distance from the centre [units]."""
    capture_distance: float = 2.0
    """Invader-guard centre distance at or below which the invader is captured [units]."""
    invader_speed: float = INVADER_SPEED_MPS / METRES_PER_UNIT
    """Invader forward speed, constant [units/s] (0.35 m/s = 1.26506 units/s)."""
    guard_speed: float = GUARD_SPEED_RATIO * INVADER_SPEED_MPS / METRES_PER_UNIT
    """Guard forward speed, constant [units/s] (0.42 m/s = 1.51807 units/s)."""
    max_turn_rate: float = 0.5
    """Magnitude of the turn-rate command; both players choose from {-w, 0, +w} [rad/s]."""
    dt: float = 0.01
    """Control period and explicit-Euler step [s]."""
    time_limit: float = 120.0
    """Game time after which the game ends as ``timeout`` [s]."""

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not math.isfinite(value) or value <= 0.0:
                raise ConfigError(f"{name}: must be a finite number > 0, got {value!r}")
        for name in ("territory_x", "territory_y"):
            if not 0.0 <= getattr(self, name) <= self.arena:
                raise ConfigError(f"{name}: must lie in [0, {self.arena:g}] (the arena)")
        if self.guard_speed <= self.invader_speed:
            raise ConfigError(
                f"guard_speed: must exceed invader_speed={self.invader_speed:g} units/s "
                "(the Apollonius geometry needs a faster guard)"
            )
        if self.dt > self.time_limit:
            raise ConfigError(f"dt: must be <= time_limit={self.time_limit:g} s")

    @property
    def speed_ratio(self) -> float:
        """``k = v_G / v_I`` [-], the Apollonius ratio (docs/rules.md §2)."""
        return self.guard_speed / self.invader_speed

    @property
    def max_steps(self) -> int:
        """Number of control steps in the time limit [-]."""
        return round(self.time_limit / self.dt)

    def kernel(self) -> KernelParams:
        """The same constants as a NamedTuple the compiled loops can read by name."""
        return KernelParams(
            arena=self.arena,
            territory_x=self.territory_x,
            territory_y=self.territory_y,
            territory_radius=self.territory_radius,
            capture_distance=self.capture_distance,
            invader_speed=self.invader_speed,
            guard_speed=self.guard_speed,
            max_turn_rate=self.max_turn_rate,
            dt=self.dt,
            max_steps=self.max_steps,
        )


DEFAULT_INVADER_START: tuple[float, float] = (5.0, 5.0)
"""The paper's test start of the invader [units] (paper 6)."""
DEFAULT_GUARD_START: tuple[float, float] = (5.0, 25.0)
"""The paper's test start of the guard [units] (paper 6)."""
