"""Apollonius geometry (docs/rules.md §2), property-based."""

import math
import time

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sim.core.geometry import apollonius_circle, closest_interception_point, distance, wrap_angle

coord = st.floats(0.0, 30.0, allow_nan=False)
K = 1.2
T = (20.0, 15.0)


@given(coord, coord, coord, coord)
def test_points_on_the_circle_are_reached_at_the_same_time(ax, ay, bx, by):
    assume(distance(ax, ay, bx, by) > 1e-3)
    cx, cy, r = apollonius_circle(ax, ay, bx, by, K)
    for angle in np.linspace(0.0, 2.0 * math.pi, 13):
        px, py = cx + r * math.cos(angle), cy + r * math.sin(angle)
        assert math.isclose(
            distance(bx, by, px, py), K * distance(ax, ay, px, py), rel_tol=1e-9, abs_tol=1e-9
        )


@given(coord, coord, coord, coord)
def test_interception_point_is_on_the_circle_with_the_speed_ratio(ax, ay, bx, by):
    assume(distance(ax, ay, bx, by) > 1e-3)
    cx, cy, r = apollonius_circle(ax, ay, bx, by, K)
    assume(distance(cx, cy, *T) > r + 1e-9)
    px, py = closest_interception_point(ax, ay, bx, by, K, *T)
    assert math.isclose(
        distance(bx, by, px, py), K * distance(ax, ay, px, py), rel_tol=1e-9, abs_tol=1e-9
    )


@settings(max_examples=200)
@given(coord, coord, coord, coord)
def test_interception_point_is_the_disk_point_closest_to_the_territory(ax, ay, bx, by):
    cx, cy, r = apollonius_circle(ax, ay, bx, by, K)
    px, py = closest_interception_point(ax, ay, bx, by, K, *T)
    best = distance(px, py, *T)
    # P* lies in the (closed) disk ...
    assert distance(cx, cy, px, py) <= r * (1 + 1e-12) + 1e-12
    # ... and no point of the disk is closer to T (boundary and interior samples).
    rng = np.random.default_rng(0)
    angles = rng.uniform(0, 2 * math.pi, 400)
    radii = r * np.sqrt(rng.uniform(0, 1, 400))
    xs, ys = cx + radii * np.cos(angles), cy + radii * np.sin(angles)
    assert np.all(np.hypot(xs - T[0], ys - T[1]) >= best - 1e-9)


@given(coord, coord, coord, coord)
def test_interception_point_is_the_territory_exactly_when_it_is_inside(ax, ay, bx, by):
    cx, cy, r = apollonius_circle(ax, ay, bx, by, K)
    assume(abs(distance(cx, cy, *T) - r) > 1e-9)
    px, py = closest_interception_point(ax, ay, bx, by, K, *T)
    inside = distance(cx, cy, *T) < r
    assert ((px, py) == T) == inside


def test_closed_form_values():
    # A = (0, 0), B = (11, 0), k = 1.2: C = (-11/0.44, 0), R = 1.2 * 11 / 0.44.
    cx, cy, r = apollonius_circle(0.0, 0.0, 11.0, 0.0, 1.2)
    assert math.isclose(cx, -25.0) and cy == 0.0 and math.isclose(r, 30.0)


@given(st.floats(-50.0, 50.0, allow_nan=False))
def test_wrap_angle_range(angle):
    wrapped = wrap_angle(angle)
    assert -math.pi < wrapped <= math.pi
    assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)
    assert math.isclose(math.sin(wrapped), math.sin(angle), abs_tol=1e-9)


@pytest.mark.parametrize(
    "angle",
    # 7.548883507210173e84 needs two reductions (found by the fuzz test's CI profile).
    [
        1e17,
        -1e17,
        5.7e16,
        1e300,
        -1e308,
        1e9 + 0.5,
        64 * math.pi + 0.1,
        7.548883507210173e84,
        -7.548883507210173e84,
        1.7976931348623157e308,
        -1.7976931348623157e308,
    ],
)
def test_wrap_angle_of_any_size_is_fast_and_in_range(angle):
    start = time.perf_counter()
    wrapped = wrap_angle(angle)
    assert time.perf_counter() - start < 0.01
    assert -math.pi < wrapped <= math.pi and isinstance(wrapped, float)


def test_wrap_angle_of_a_non_finite_angle_is_nan():
    assert math.isnan(wrap_angle(math.inf)) and math.isnan(wrap_angle(math.nan))


def test_wrap_angle_keeps_the_turn_by_turn_bits_for_ordinary_headings():
    for angle in np.linspace(-60 * math.pi, 60 * math.pi, 2001):
        expected = float(angle)
        while expected > math.pi:
            expected -= 2.0 * math.pi
        while expected <= -math.pi:
            expected += 2.0 * math.pi
        assert wrap_angle(float(angle)) == expected


def test_the_radius_aware_point_from_the_papers_start():
    from sim.core.geometry import radius_aware_point

    m = radius_aware_point(5.0, 5.0, 5.0, 25.0, 1.2, 2.0, 20.0, 15.0)
    assert distance(*m, 20.0, 15.0) == pytest.approx(4.490, abs=5e-4)


@pytest.mark.parametrize("seed", range(20))
def test_the_radius_aware_point_is_the_closest_safe_point(seed):
    # An independent check on a dense cloud of points: none safe and closer to T than M*,
    # and M* itself safe (to 1e-6), with the capture radius r.
    from sim.core.geometry import closest_interception_point, radius_aware_point

    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.0, 30.0, 2), rng.uniform(0.0, 30.0, 2)
    while np.hypot(*(a - b)) <= 2.5:
        b = rng.uniform(0.0, 30.0, 2)
    k, r, t = 1.2, 2.0, np.array([20.0, 15.0])
    m = np.array(radius_aware_point(*a, *b, k, r, *t))
    assert np.hypot(*(b - m)) - k * np.hypot(*(a - m)) >= r - 1e-6
    pts = rng.uniform(-20.0, 50.0, (200_000, 2))
    safe = np.hypot(*(b - pts).T) - k * np.hypot(*(a - pts).T) >= r
    if safe.any():
        assert np.hypot(*(pts[safe] - t).T).min() >= np.hypot(*(m - t)) - 1e-6
    # Without a radius, M* is the paper's P*.
    p = closest_interception_point(*a, *b, k, *t)
    assert np.allclose(radius_aware_point(*a, *b, k, 0.0, *t), p, atol=1e-6)
