"""Apollonius geometry of the faster guard (docs/rules.md §2, paper 3.1, Fig. 2).

With ``k = v_G / v_I > 1``, the points the invader at ``A`` reaches before the guard at ``B``
(capture radius ignored) form the disk inside the Apollonius circle
``C = (k^2 A - B) / (k^2 - 1)``, ``R = k |A - B| / (k^2 - 1)``. The paper's eq. (3) is garbled
in print; this is its closed form.

The functions are scalar and ``register_jitable``: plain Python when called from Python,
compiled inline when called from the numba game loop.
"""

from __future__ import annotations

import math

import numpy as np

from sim.util.jit import register_jitable

_WRAP_EXACT = 64.0 * math.pi
"""Angles within this [rad] are wrapped turn by turn, exactly as they always were."""


@register_jitable
def wrap_angle(angle: float) -> float:
    """Wrap an angle into ``(-pi, pi]`` [rad], in constant time; not finite gives NaN."""
    if not math.isfinite(angle):
        return math.nan
    while not -_WRAP_EXACT < angle < _WRAP_EXACT:
        # Far out (a user's 1e17, a noise of 1e9): each reduction leaves at most a few ulps of
        # the angle (1e69 of 7.5e84), so a huge angle takes two or three of them, then a turn
        # or two below. Its last bits are rounding noise, as the angle's own were.
        angle -= 2.0 * math.pi * float(np.floor(angle / (2.0 * math.pi) + 0.5))
    # Subtraction loops rather than fmod: exact for the few turns a heading accumulates, and
    # identical in plain Python and numba (which has no math.fmod).
    while angle > math.pi:
        angle -= 2.0 * math.pi
    while angle <= -math.pi:
        angle += 2.0 * math.pi
    return angle


@register_jitable
def distance(x1: float, y1: float, x2: float, y2: float) -> float:
    """Euclidean distance [units].

    ``sqrt`` is correctly rounded everywhere, unlike ``hypot`` (CPython and libm differ in the
    last bit), so the compiled and the plain loop compute the very same numbers.
    """
    dx = x2 - x1
    dy = y2 - y1
    return math.sqrt(dx * dx + dy * dy)


@register_jitable
def heading_to(x: float, y: float, tx: float, ty: float) -> float:
    """Global heading from ``(x, y)`` towards ``(tx, ty)`` in ``(-pi, pi]`` [rad]."""
    return math.atan2(ty - y, tx - x)


@register_jitable
def apollonius_circle(
    ax: float, ay: float, bx: float, by: float, k: float
) -> tuple[float, float, float]:
    """Centre ``(cx, cy)`` [units] and radius ``r`` [units] of the invader's dominance disk.

    ``(ax, ay)`` is the invader, ``(bx, by)`` the guard, ``k > 1`` the guard/invader speed ratio.
    """
    k2 = k * k
    den = k2 - 1.0
    cx = (k2 * ax - bx) / den
    cy = (k2 * ay - by) / den
    r = k * distance(ax, ay, bx, by) / den
    return cx, cy, r


@register_jitable
def closest_interception_point(
    ax: float, ay: float, bx: float, by: float, k: float, tx: float, ty: float
) -> tuple[float, float]:
    """The point ``P*`` of the invader's disk closest to the territory centre ``T`` [units].

    ``P* = T`` when ``T`` lies in the disk (the invader gets there first); otherwise ``P*`` is
    where the segment from the disk centre to ``T`` crosses the circle (docs/rules.md §2).
    """
    cx, cy, r = apollonius_circle(ax, ay, bx, by, k)
    dist = distance(cx, cy, tx, ty)
    if dist <= r:
        return tx, ty
    scale = r / dist
    return cx + scale * (tx - cx), cy + scale * (ty - cy)


_RADIUS_AWARE_GRID = 360
"""Directions from the invader sampled before the closest one is refined [-]."""
_GOLDEN = 0.6180339887498949
_GRID_STEP = 2.0 * math.pi / _RADIUS_AWARE_GRID
"""Angle between two sampled directions [rad]."""
# Each sampled direction's cosine and sine, computed once: the very values math.cos and
# math.sin give at i * _GRID_STEP, so the search below returns the same bits as computing them
# at every call, in about a third of the time (the grid is most of M*'s cost).
_GRID_COS = np.array([math.cos(i * _GRID_STEP) for i in range(_RADIUS_AWARE_GRID)])
_GRID_SIN = np.array([math.sin(i * _GRID_STEP) for i in range(_RADIUS_AWARE_GRID)])


@register_jitable
def _safe_reach(dx: float, dy: float, k: float, r: float, ux: float, uy: float) -> float:
    # How far the invader can go along the unit direction u and still arrive safely: the root
    # s of |D - s u| = k s + r (D the guard's offset from the invader), which is unique because
    # the left side grows at most at rate 1 and the right at rate k > 1.
    b = k * r + dx * ux + dy * uy
    a = k * k - 1.0
    c = r * r - dx * dx - dy * dy  # < 0 while the players are more than r apart
    disc = b * b - a * c
    return (-b + math.sqrt(max(disc, 0.0))) / a


@register_jitable
def _gap_along(
    ax: float, ay: float, dx: float, dy: float, k: float, r: float, tx: float, ty: float,
    ux: float, uy: float,
) -> float:  # fmt: skip
    # Distance [units] to T from the farthest safe point along the unit direction u.
    s = max(_safe_reach(dx, dy, k, r, ux, uy), 0.0)
    return distance(ax + s * ux, ay + s * uy, tx, ty)


@register_jitable
def _gap_to_territory(
    ax: float, ay: float, dx: float, dy: float, k: float, r: float, tx: float, ty: float, th: float
) -> float:
    return _gap_along(ax, ay, dx, dy, k, r, tx, ty, math.cos(th), math.sin(th))


@register_jitable
def radius_aware_point(
    ax: float, ay: float, bx: float, by: float, k: float, r: float, tx: float, ty: float
) -> tuple[float, float]:
    """The point ``M*`` the invader reaches safely that lies closest to ``T`` [units].

    The capture radius ``r`` counts: the invader at ``A`` reaches ``M`` safely when
    ``k |A M| + r <= |B M|`` (``B`` the guard, ``k`` the speed ratio). ``M* = T`` when ``T`` is
    such a point; otherwise it lies on the boundary of that set, which meets every ray from
    ``A`` once (:func:`_safe_reach`, in closed form): the direction closest to ``T`` is found on
    a grid of :data:`_RADIUS_AWARE_GRID` directions, then refined by golden-section search to
    well under 1e-6 units (docs/rules.md §2).
    """
    if distance(bx, by, tx, ty) - k * distance(ax, ay, tx, ty) >= r:
        return tx, ty
    dx, dy = bx - ax, by - ay
    step = _GRID_STEP
    best, best_gap = 0.0, math.inf
    for i in range(_RADIUS_AWARE_GRID):
        gap = _gap_along(ax, ay, dx, dy, k, r, tx, ty, _GRID_COS[i], _GRID_SIN[i])
        if gap < best_gap:
            best, best_gap = i * step, gap
    lo, hi = best - step, best + step
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1 = _gap_to_territory(ax, ay, dx, dy, k, r, tx, ty, x1)
    f2 = _gap_to_territory(ax, ay, dx, dy, k, r, tx, ty, x2)
    while hi - lo > 1e-10:  # [rad]; times a reach of at most ~60 units, far below 1e-6
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _GOLDEN * (hi - lo)
            f1 = _gap_to_territory(ax, ay, dx, dy, k, r, tx, ty, x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _GOLDEN * (hi - lo)
            f2 = _gap_to_territory(ax, ay, dx, dy, k, r, tx, ty, x2)
    th = 0.5 * (lo + hi)
    ux, uy = math.cos(th), math.sin(th)
    s = max(_safe_reach(dx, dy, k, r, ux, uy), 0.0)
    return ax + s * ux, ay + s * uy


AIM_TERRITORY, AIM_INTERCEPTION, AIM_RADIUS_AWARE = 0, 1, 2
"""What :func:`aim_point` aims at: the territory centre ``T``, ``P*`` or ``M*``."""


@register_jitable
def aim_point(aim: int, ix: float, iy: float, gx: float, gy: float, p) -> tuple[float, float]:
    """The point [units] a strategy of the pair steers to: ``T``, ``P*`` or ``M*`` (§2).

    ``aim`` is :data:`AIM_TERRITORY`, :data:`AIM_INTERCEPTION` or :data:`AIM_RADIUS_AWARE`;
    the invader at ``(ix, iy)``, the guard at ``(gx, gy)``; ``p`` a
    :class:`sim.core.config.KernelParams` (speeds, capture radius, territory centre). The one
    place the analytic strategies and the aimed learners take their points from.
    """
    tx, ty = p.territory_x, p.territory_y
    if aim == AIM_TERRITORY:
        return tx, ty
    k = p.guard_speed / p.invader_speed
    if aim == AIM_RADIUS_AWARE:
        return radius_aware_point(ix, iy, gx, gy, k, p.capture_distance, tx, ty)
    return closest_interception_point(ix, iy, gx, gy, k, tx, ty)
