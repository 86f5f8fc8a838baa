"""Partitions, firing strengths, the sparse rule evaluation vs the dense form (paper 4.1, eq. 5)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from learning.fuzzy import (
    MAX_FIRING,
    default_rule_base,
    fire_rules,
    firing_strengths_dense,
    memberships,
)
from sim.core.inputs import state_inputs

RB = default_rule_base()
thetas = st.floats(0.0, 2.0 * math.pi, exclude_max=True, allow_nan=False)
dists = st.floats(-40.0, 40.0, allow_nan=False)


def sparse(theta, d1, d2):
    idx = np.zeros(MAX_FIRING, dtype=np.int64)
    w = np.zeros(MAX_FIRING)
    n = fire_rules(theta, d1, d2, RB, idx, w)
    return idx[:n].copy(), w[:n].copy()


def test_rule_base_shape():
    assert RB.n_rules == 225 and RB.n_actions == 8
    assert_allclose(
        RB.actions,
        [
            -3 * math.pi / 4,
            -math.pi / 2,
            -math.pi / 4,
            0,
            math.pi / 4,
            math.pi / 2,
            3 * math.pi / 4,
            math.pi,
        ],
    )


def test_golden_memberships():
    assert_allclose(memberships(math.pi / 8, RB.theta_centres), [0.5, 0.5, 0, 0, 0, 0, 0, 0, 0])
    assert_allclose(
        memberships(1.0, RB.theta_centres)[1:3], [0.7267604552648372, 0.2732395447351628]
    )
    assert_allclose(memberships(-12.5, RB.d_centres), [0.25, 0.75, 0, 0, 0])
    assert_allclose(memberships(-35.0, RB.d_centres), [1, 0, 0, 0, 0])  # shoulder
    assert_allclose(memberships(20.0, RB.d_centres), [0, 0, 0, 0, 1])


def test_golden_firing_strengths():
    idx, w = sparse(1.0, 20.0, -20.0)
    assert list(idx) == [(1 * 5 + 4) * 5 + 0, (2 * 5 + 4) * 5 + 0]
    assert_allclose(w, [0.7267604552648372, 0.2732395447351628])
    idx, w = sparse(math.pi / 8, 5.0, -15.0)
    assert list(idx) == [10, 11, 15, 16, 35, 36, 40, 41]
    assert_allclose(w, np.full(8, 0.125))
    idx, w = sparse(0.0, 0.0, 0.0)  # all three inputs on a set centre: one rule
    assert list(idx) == [12] and list(w) == [1.0]
    idx, w = sparse(3 * math.pi / 4 + 0.1, -12.5, 7.5)
    assert_allclose(w[3], (1 - 0.1 / (math.pi / 4)) * 0.75 * 0.75)


@given(thetas, dists, dists)
def test_sparse_equals_dense(theta, d1, d2):
    idx, w = sparse(theta, d1, d2)
    dense = firing_strengths_dense(theta, d1, d2, RB)
    assert 1 <= len(idx) <= 8
    assert np.all(w > 0)
    expected = np.zeros(RB.n_rules)
    expected[idx] = w
    assert_allclose(expected, dense, atol=1e-15)
    assert set(np.flatnonzero(dense)) == set(idx)


@given(thetas, dists, dists)
def test_partition_of_unity(theta, d1, d2):
    for x, c in ((theta, RB.theta_centres), (d1, RB.d_centres), (d2, RB.d_centres)):
        mu = memberships(x, c)
        assert mu.sum() == pytest.approx(1.0)
        assert np.count_nonzero(mu) <= 2
    assert sparse(theta, d1, d2)[1].sum() == pytest.approx(1.0)


def test_inputs():
    theta, d1, d2 = state_inputs(5.0, 5.0, 5.0, 25.0, 20.0, 15.0, 20.0)
    assert theta == pytest.approx(math.atan2(10.0, 15.0))
    assert (d1, d2) == (0.0, 20.0)
    theta, d1, d2 = state_inputs(25.0, 20.0, 0.0, 0.0, 20.0, 15.0, 20.0)
    assert theta == pytest.approx(math.atan2(-5.0, -5.0) + 2 * math.pi)  # into [0, 2 pi)
    assert (d1, d2) == (-20.0, -20.0)  # clipped
