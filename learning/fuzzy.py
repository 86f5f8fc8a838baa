"""Triangular partitions and the 225-rule base (paper 4.1, eq. 5; docs/rules.md §3).

The inputs ``x = (theta, d1, d2)`` are the game's (:func:`sim.core.inputs.state_inputs`): the
line-of-sight angle to the territory in ``[0, 2 pi)`` and the Manhattan components of the
invader-guard offset, clipped to the outer set centres. Each input has a triangular partition
of unity; at most two sets fire per input, so at most ``2^3 = 8`` of the 225 rules fire, and
only those are evaluated (:func:`fire_rules`).
:func:`firing_strengths_dense` is the plain 225-rule form the tests compare against.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.core.inputs import D_LIMIT, HEADINGS
from sim.util.jit import register_jitable

THETA_CENTRES: tuple[float, ...] = tuple(k * math.pi / 4.0 for k in range(9))
"""Centres of the 9 angle sets ZE, SS, SM, SL, MS, MM, ML, LS, LM [rad] (paper 4.1)."""
DISTANCE_CENTRES: tuple[float, ...] = (-D_LIMIT, -D_LIMIT / 2, 0.0, D_LIMIT / 2, D_LIMIT)
"""Centres of the 5 sets LN, SN, ZE, SP, LP of d1 and d2 [units] (paper 4.1): -20 to 20, the
outer ones at the inputs' clip."""
ACTIONS: tuple[float, ...] = HEADINGS
"""The action set A: the eight desired global headings [rad] (paper 4.2)."""
MAX_FIRING = 8
"""At most this many rules fire at once (2 sets per input, 3 inputs)."""


class RuleBase(NamedTuple):
    """The immutable rule base: partitions and action set, as arrays the kernels read."""

    theta_centres: np.ndarray
    """Angle set centres, ascending [rad]."""
    d_centres: np.ndarray
    """Distance set centres, ascending, shared by d1 and d2 [units]."""
    actions: np.ndarray
    """Action set [rad]."""

    @property
    def n_rules(self) -> int:
        """Number of rules, ``len(theta) * len(d)^2`` (225)."""
        return len(self.theta_centres) * len(self.d_centres) ** 2

    @property
    def n_actions(self) -> int:
        """Number of actions (8)."""
        return len(self.actions)


def default_rule_base() -> RuleBase:
    """The paper's rule base: 9 x 5 x 5 rules, 8 actions."""
    return RuleBase(
        theta_centres=np.array(THETA_CENTRES, dtype=np.float64),
        d_centres=np.array(DISTANCE_CENTRES, dtype=np.float64),
        actions=np.array(ACTIONS, dtype=np.float64),
    )


@register_jitable
def _active_pair(x: float, centres: np.ndarray) -> tuple[int, float, float]:
    """Index ``k`` and the memberships of sets ``k`` and ``k + 1`` at ``x``.

    ``x`` beyond the outer centres belongs fully to the outer set (shoulders).
    """
    last = centres.shape[0] - 1
    if x <= centres[0]:
        return 0, 1.0, 0.0
    if x >= centres[last]:
        return last - 1, 0.0, 1.0
    k = 0
    while x > centres[k + 1]:
        k += 1
    # Both sides from the triangle definitions (not 1 - upper), so the sets that fire are
    # exactly those of the dense form even where one degree rounds to almost nothing.
    width = centres[k + 1] - centres[k]
    return k, (centres[k + 1] - x) / width, (x - centres[k]) / width


@register_jitable
def fire_rules(
    theta: float, d1: float, d2: float, rb: RuleBase, idx: np.ndarray, w: np.ndarray
) -> int:
    """Fill ``idx``/``w`` with the firing rules and their normalised strengths; return their count.

    Product t-norm, normalised to sum 1 (paper eq. 5). Rule index
    ``l = (i_theta * 5 + i_d1) * 5 + i_d2``. Only rules with ``phi_l > 0`` are listed (<= 8).
    """
    nd = rb.d_centres.shape[0]
    ti, t0, t1 = _active_pair(theta, rb.theta_centres)
    ai, a0, a1 = _active_pair(d1, rb.d_centres)
    bi, b0, b1 = _active_pair(d2, rb.d_centres)
    n = 0
    total = 0.0
    for dt in range(2):
        mt = t0 if dt == 0 else t1
        if mt == 0.0:
            continue
        for da in range(2):
            ma = a0 if da == 0 else a1
            if ma == 0.0:
                continue
            for db in range(2):
                mb = b0 if db == 0 else b1
                if mb == 0.0:
                    continue
                strength = mt * ma * mb
                if strength == 0.0:  # tiny degrees can underflow to 0: not firing
                    continue
                idx[n] = ((ti + dt) * nd + ai + da) * nd + bi + db
                w[n] = strength
                total += strength
                n += 1
    scale = 1.0 / total
    for k in range(n):
        w[k] = w[k] * scale
    return n


def memberships(x: float, centres: np.ndarray) -> np.ndarray:
    """Membership degree of ``x`` in every triangular set of a partition (dense form) [-]."""
    c = np.asarray(centres, dtype=np.float64)
    x = min(max(x, c[0]), c[-1])
    mu = np.zeros(len(c))
    for k in range(len(c)):
        if k > 0 and c[k - 1] <= x <= c[k]:
            mu[k] = (x - c[k - 1]) / (c[k] - c[k - 1])
        if k < len(c) - 1 and c[k] <= x <= c[k + 1]:
            mu[k] = max(mu[k], (c[k + 1] - x) / (c[k + 1] - c[k]))
    return mu


def firing_strengths_dense(theta: float, d1: float, d2: float, rb: RuleBase) -> np.ndarray:
    """Normalised firing strength of all rules (paper eq. 5), the dense reference [-]."""
    prod = np.einsum(
        "i,j,k->ijk",
        memberships(theta, rb.theta_centres),
        memberships(d1, rb.d_centres),
        memberships(d2, rb.d_centres),
    ).ravel()
    return prod / prod.sum()
