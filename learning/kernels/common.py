"""What every compiled game loop shares: the players' move, the trajectory rows, the factors.

Each piece is ``register_jitable``: the loops of :mod:`.pair`, :mod:`.guard` and :mod:`.team`
inline the very same code, compiled or as plain Python.
"""

from __future__ import annotations

import math

import numpy as np

from learning.facl import ACFactors
from learning.fql import StepFactors
from sim.core.config import KernelParams
from sim.core.kinematics import euler_step, steer
from sim.core.rules import outcome_after_step
from sim.util.jit import register_jitable


@register_jitable
def play_step(
    p: KernelParams,
    desired_i: float,
    desired_g: float,
    ix: float,
    iy: float,
    iphi: float,
    gx: float,
    gy: float,
    gphi: float,
    trajectory: np.ndarray,
    step: int,
    record: bool,
) -> tuple[float, float, float, float, float, float, int]:
    """Control step ``step -> step + 1`` of a 1v1 game: move both players, judge the new poses.

    Both players steer to their desired headings [rad] and take one Euler step each (every
    game loop moves them this way). When ``record``, both turn rates [rad/s] go to row
    ``step`` of ``trajectory`` and the new poses to row ``step + 1``. Returns ``(ix, iy,
    iphi, gx, gy, gphi, outcome code)`` after the step [units, rad] (the rules of
    :func:`sim.core.rules.outcome_after_step`; no bodies, no touch).
    """
    w_i = steer(desired_i, iphi, p.max_turn_rate, p.dt)
    w_g = steer(desired_g, gphi, p.max_turn_rate, p.dt)
    nix, niy, niphi = euler_step(ix, iy, iphi, p.invader_speed, w_i, p.dt, p.arena)
    ngx, ngy, ngphi = euler_step(gx, gy, gphi, p.guard_speed, w_g, p.dt, p.arena)
    if record:
        trajectory[step, 6] = w_i
        trajectory[step, 7] = w_g
        record_pose(trajectory, step + 1, nix, niy, niphi, ngx, ngy, ngphi)
    code = outcome_after_step(nix, niy, ngx, ngy, step + 1, False, p)
    return nix, niy, niphi, ngx, ngy, ngphi, code


@register_jitable
def record_pose(
    trajectory: np.ndarray,
    row: int,
    ix: float,
    iy: float,
    iphi: float,
    gx: float,
    gy: float,
    gphi: float,
) -> None:
    """Both poses [units, rad] in row ``row`` of ``trajectory``; its turn rates not yet known."""
    trajectory[row, 0] = ix
    trajectory[row, 1] = iy
    trajectory[row, 2] = iphi
    trajectory[row, 3] = gx
    trajectory[row, 4] = gy
    trajectory[row, 5] = gphi
    trajectory[row, 6] = math.nan
    trajectory[row, 7] = math.nan


def fql_floats(f: StepFactors) -> StepFactors:
    """``f`` with every float field a float: one compiled signature, not one per int passed."""
    return StepFactors(*(float(v) for v in f[:5]), int(f.defuzz))


def ac_floats(f: ACFactors) -> ACFactors:
    """``f`` with every float field a float (see :func:`fql_floats`)."""
    return ACFactors(*(float(v) for v in f[:-3]), int(f.hold), int(f.inputs), int(f.defuzz))
