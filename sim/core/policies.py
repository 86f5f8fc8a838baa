"""Fixed strategies: optimal and irrational guards, NE and straight invaders (docs/rules.md §2).

Beside the paper's pair, the radius-aware pair ``optimal-r`` / ``ne-r`` steers towards ``M*``,
the safe point closest to the territory when the capture radius counts.

Every policy looks at the game state (both poses), picks a desired global heading and turns
it into a turn-rate command with the shared steering rule (:func:`sim.core.kinematics.steer`).
The heading functions are ``register_jitable`` so the compiled game loop runs the same code.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from sim.core.config import GameConfig, KernelParams, kernel_params_from
from sim.core.geometry import (
    AIM_INTERCEPTION,
    AIM_RADIUS_AWARE,
    AIM_TERRITORY,
    aim_point,
    heading_to,
)
from sim.core.kinematics import steer
from sim.util import jit
from sim.util.jit import register_jitable

# Policy codes the compiled loop dispatches on.
GUARD_OPTIMAL = 0
GUARD_IRRATIONAL = 1
GUARD_OPTIMAL_R = 2
INVADER_NE = 0
INVADER_STRAIGHT = 1
INVADER_FQL = 2
INVADER_NE_R = 3

GUARDS: dict[str, int] = {
    "optimal": GUARD_OPTIMAL,
    "irrational": GUARD_IRRATIONAL,
    "optimal-r": GUARD_OPTIMAL_R,
}
"""Guard strategy names (paper 3.1, 3.2; ``optimal-r``: towards ``M*``) and their codes."""
FIXED_INVADERS: dict[str, int] = {
    "ne": INVADER_NE,
    "straight": INVADER_STRAIGHT,
    "ne-r": INVADER_NE_R,
}
"""Non-learning invader names (``ne-r``: towards ``M*``) and their codes."""


class Pose(NamedTuple):
    """A planar pose: position [units] and heading [rad]."""

    x: float
    y: float
    phi: float


class GameState(NamedTuple):
    """What a policy sees: both players' poses."""

    invader: Pose
    guard: Pose


@register_jitable
def guard_heading(kind: int, ix: float, iy: float, gx: float, gy: float, p) -> float:
    """Desired guard heading [rad]: to ``P*`` (optimal), ``M*`` (optimal-r) or the invader."""
    if kind == GUARD_IRRATIONAL:
        return heading_to(gx, gy, ix, iy)
    aim = AIM_RADIUS_AWARE if kind == GUARD_OPTIMAL_R else AIM_INTERCEPTION
    px, py = aim_point(aim, ix, iy, gx, gy, p)
    return heading_to(gx, gy, px, py)


@register_jitable
def fixed_invader_heading(kind: int, ix: float, iy: float, gx: float, gy: float, p) -> float:
    """Desired heading [rad] of a fixed invader: to ``P*`` (ne), ``M*`` (ne-r) or ``T``."""
    aim = AIM_INTERCEPTION
    if kind == INVADER_STRAIGHT:
        aim = AIM_TERRITORY
    elif kind == INVADER_NE_R:
        aim = AIM_RADIUS_AWARE
    px, py = aim_point(aim, ix, iy, gx, gy, p)
    return heading_to(ix, iy, px, py)


class Policy(Protocol):
    """A player: turns the observed state into a turn-rate command [rad/s]."""

    name: str

    def reset(self) -> None:
        """Prepare for a new game."""

    def command(self, state: GameState) -> float:
        """Turn-rate command [rad/s] for the next control period."""

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        """See the result of the last step (learners update here; others ignore it)."""


@register_jitable
def fixed_command(
    is_guard: bool,
    kind: int,
    ix: float,
    iy: float,
    iphi: float,
    gx: float,
    gy: float,
    gphi: float,
    params: np.ndarray,
) -> float:
    """Turn-rate command [rad/s] of a fixed strategy; ``params`` is a KernelParams as floats.

    Flat arguments, for the reason given at :func:`sim.core.config.kernel_params_from`.
    """
    p = kernel_params_from(params)
    return steering_command(is_guard, kind, ix, iy, iphi, gx, gy, gphi, p)


@register_jitable
def steering_command(
    is_guard: bool,
    kind: int,
    ix: float,
    iy: float,
    iphi: float,
    gx: float,
    gy: float,
    gphi: float,
    p: KernelParams,
) -> float:
    """Turn-rate command [rad/s] of a fixed strategy: its desired heading, steered to."""
    if is_guard:
        return steer(guard_heading(kind, ix, iy, gx, gy, p), gphi, p.max_turn_rate, p.dt)
    return steer(fixed_invader_heading(kind, ix, iy, gx, gy, p), iphi, p.max_turn_rate, p.dt)


fixed_command_compiled = jit.compiled(fixed_command)


class _SteeringPolicy:
    """A fixed strategy: a desired-heading function plus the shared steering rule."""

    name = ""
    _is_guard = False

    def __init__(self, config: GameConfig, kind: int, compiled: bool = True) -> None:
        self._p = config.kernel()
        self._params = np.array(self._p, dtype=np.float64)
        self._kind = kind
        self._compiled = compiled
        # The build itself, resolved once: a step calls it without the lazy wrapper.
        self._command = fixed_command_compiled.dispatcher if compiled else None

    def reset(self) -> None:
        pass

    def command(self, state: GameState) -> float:
        (ix, iy, iphi), (gx, gy, gphi) = state
        if self._compiled:
            return self._command(
                self._is_guard, self._kind, ix, iy, iphi, gx, gy, gphi, self._params
            )
        # Plain Python: the rules directly (no flat packing; see fixed_command).
        return steering_command(self._is_guard, self._kind, ix, iy, iphi, gx, gy, gphi, self._p)

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        pass


class Guard(_SteeringPolicy):
    """The optimal (paper 3.1) or irrational (paper 3.2) guard.

    ``compiled=False`` runs the plain Python form of the same rules (benchmark baselines).
    """

    _is_guard = True

    def __init__(self, config: GameConfig, strategy: str, compiled: bool = True) -> None:
        super().__init__(config, _code(GUARDS, strategy, "guard"), compiled)
        self.name = strategy


class FixedInvader(_SteeringPolicy):
    """The Nash-equilibrium benchmark invader (``ne``) or the naive ``straight`` one."""

    def __init__(self, config: GameConfig, strategy: str, compiled: bool = True) -> None:
        super().__init__(config, _code(FIXED_INVADERS, strategy, "invader"), compiled)
        self.name = strategy


def _code(table: dict[str, int], name: str, field: str) -> int:
    if name not in table:
        raise ValueError(f"{field}: unknown strategy {name!r}; allowed: {', '.join(table)}")
    return table[name]


def pose_array(invader: Pose, guard: Pose) -> np.ndarray:
    """Both poses as the float64 ``[ix, iy, iphi, gx, gy, gphi]`` vector the kernels take."""
    return np.array([*invader, *guard], dtype=np.float64)
