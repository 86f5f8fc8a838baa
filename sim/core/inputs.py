"""What a learning player is given: the state inputs, the step reward, the eight headings.

These belong to the game's definition (docs/rules.md §3), not to any one learner: the FQL
invader, the Gymnasium and PettingZoo environments and any other learner see the same
``(theta, d1, d2)`` and are paid the same eq. (12) reward. All are plain functions that the
compiled loops inline.
"""

from __future__ import annotations

import math

from sim.core.geometry import aim_point, distance
from sim.util.jit import register_jitable

D_LIMIT: float = 20.0
"""Clip of the offset inputs ``d1, d2`` [units]."""
HEADINGS: tuple[float, ...] = tuple(k * math.pi / 4.0 for k in (-3, -2, -1, 0, 1, 2, 3, 4))
"""The eight desired global headings a discrete player chooses from [rad] (paper 4.2)."""


@register_jitable
def state_inputs(
    ix: float, iy: float, gx: float, gy: float, tx: float, ty: float, d_limit: float
) -> tuple[float, float, float]:
    """``(theta [rad], d1 [units], d2 [units])`` from the invader, guard and territory positions.

    ``theta = atan2(y_T - y_I, x_T - x_I)`` in ``[0, 2 pi)``; ``d1 = x_G - x_I`` and
    ``d2 = y_G - y_I`` clipped to ``[-d_limit, d_limit]`` (docs/rules.md §3).
    """
    theta = math.atan2(ty - iy, tx - ix)
    if theta < 0.0:
        theta += 2.0 * math.pi
    d1 = min(max(gx - ix, -d_limit), d_limit)
    d2 = min(max(gy - iy, -d_limit), d_limit)
    return theta, d1, d2


INPUT_KINDS: tuple[str, ...] = ("territory", "interception", "radius-aware")
"""What an actor-critic invader's angle input ``theta`` looks at (docs/rules.md §3): the
territory centre T (the paper's line of sight), ``P*`` or ``M*`` of its pair with the guard
(§2). ``d1, d2`` are the guard's offset in every kind. The code of a kind is its index, which
is :func:`sim.core.geometry.aim_point`'s code of that point."""


@register_jitable
def aimed_inputs(
    kind: int, ix: float, iy: float, gx: float, gy: float, p, d_limit: float
) -> tuple[float, float, float]:
    """:func:`state_inputs` with ``theta`` the line of sight to the point of input kind ``kind``.

    ``kind`` is a code of :data:`INPUT_KINDS`: ``T`` itself, ``P*`` or ``M*`` of the invader at
    ``(ix, iy)`` against the guard at ``(gx, gy)`` [units] (``p``: a
    :class:`sim.core.config.KernelParams`). ``theta`` [rad] in ``[0, 2 pi)``; ``d1, d2`` the
    clipped guard offset [units], as for the paper's inputs.
    """
    tx, ty = aim_point(kind, ix, iy, gx, gy, p)
    return state_inputs(ix, iy, gx, gy, tx, ty, d_limit)


@register_jitable
def reward(d_it0: float, d_it1: float, d_ig0: float, d_ig1: float, k: float, j: float) -> float:
    """``r = K (d_IT(t) - d_IT(t+1)) - J (d_IG(t) - d_IG(t+1))`` (eq. 12); distances [units]."""
    return k * (d_it0 - d_it1) - j * (d_ig0 - d_ig1)


@register_jitable
def position_reward(
    ix0: float,
    iy0: float,
    gx0: float,
    gy0: float,
    ix1: float,
    iy1: float,
    gx1: float,
    gy1: float,
    tx: float,
    ty: float,
    k: float,
    j: float,
) -> float:
    """:func:`reward` of a step, from positions [units].

    Invader and guard at ``t`` (``0``) and ``t + 1`` (``1``); territory centre ``(tx, ty)``.
    """
    return reward(
        distance(ix0, iy0, tx, ty),
        distance(ix1, iy1, tx, ty),
        distance(ix0, iy0, gx0, gy0),
        distance(ix1, iy1, gx1, gy1),
        k,
        j,
    )


@register_jitable
def guard_inputs(
    ix: float, iy: float, gx: float, gy: float, tx: float, ty: float, d_limit: float
) -> tuple[float, float, float]:
    """A learning guard's ``(theta_G [rad], e1 [units], e2 [units])`` (docs/rules.md §7).

    ``theta_G = atan2(y_T - y_G, x_T - x_G)`` in ``[0, 2 pi)``; ``e1 = x_I - x_G`` and
    ``e2 = y_I - y_G`` clipped to ``[-d_limit, d_limit]``: the invader's inputs with the two
    players' roles exchanged, so the same partitions and rules serve both sides.
    """
    return state_inputs(gx, gy, ix, iy, tx, ty, d_limit)


@register_jitable
def guard_aimed_inputs(
    kind: int, ix: float, iy: float, gx: float, gy: float, p, d_limit: float
) -> tuple[float, float, float]:
    """:func:`guard_inputs` with ``theta_G`` the guard's line of sight to the point of ``kind``.

    ``kind`` is a code of :data:`INPUT_KINDS`: the territory centre T (the guard's own inputs),
    ``P*`` or ``M*`` of the invader at ``(ix, iy)`` against the guard at ``(gx, gy)`` [units]
    (``p``: a :class:`sim.core.config.KernelParams`): the point the analytic guards head for.
    ``e1, e2`` stay the invader's clipped offset [units].
    """
    tx, ty = aim_point(kind, ix, iy, gx, gy, p)
    return state_inputs(gx, gy, ix, iy, tx, ty, d_limit)


@register_jitable
def guard_reward(
    d_it0: float, d_it1: float, d_ig0: float, d_ig1: float, k: float, j: float
) -> float:
    """``r_G = K (d_IT(t+1) - d_IT(t)) + J (d_IG(t) - d_IG(t+1))``; distances [units].

    The guard is paid for the invader moving away from the territory and for closing in on
    the invader (docs/rules.md §7): the negation of :func:`reward`, so the learners pay a guard
    ``-position_reward(...)``.
    """
    return k * (d_it1 - d_it0) + j * (d_ig0 - d_ig1)
