"""The ideal unicycle (paper eq. 2), its explicit-Euler step, and the heading steering rule.

Scalar ``register_jitable`` functions: plain Python from Python, compiled inline in the numba
game loop, so both loops run exactly these rules.
"""

from __future__ import annotations

import math

from sim.core.geometry import wrap_angle
from sim.util.jit import register_jitable


@register_jitable
def euler_step(
    x: float, y: float, phi: float, v: float, omega: float, dt: float, arena: float
) -> tuple[float, float, float]:
    """One explicit-Euler step of paper eq. (2) with the border rule (docs/rules.md §1).

    Position moves with the heading at the start of the step, then the heading turns:
    ``x += dt v cos(phi)``, ``y += dt v sin(phi)``, ``phi += dt omega``. A step that would
    leave ``[0, arena]^2`` keeps the old position; the heading still turns.

    ``x, y`` [units], ``phi`` [rad], ``v`` [units/s], ``omega`` [rad/s], ``dt`` [s].
    """
    nx = x + dt * v * math.cos(phi)
    ny = y + dt * v * math.sin(phi)
    if nx < 0.0 or nx > arena or ny < 0.0 or ny > arena:
        nx = x
        ny = y
    return nx, ny, phi + dt * omega


@register_jitable
def steer(desired: float, phi: float, max_turn_rate: float, dt: float) -> float:
    """Turn-rate command [rad/s] steering heading ``phi`` to ``desired`` [rad] (docs/rules.md §1).

    ``+max_turn_rate`` if the wrapped error exceeds half a step's turn, ``-max_turn_rate`` if
    it is below minus that, else 0: a bang-bang rule with a dead band of one step's turn.
    """
    err = wrap_angle(desired - phi)
    band = 0.5 * max_turn_rate * dt
    if err > band:
        return max_turn_rate
    if err < -band:
        return -max_turn_rate
    return 0.0
