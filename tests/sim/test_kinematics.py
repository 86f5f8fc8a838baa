"""The unicycle's explicit-Euler step, border rule and steering rule (docs/rules.md §1)."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.core.config import GameConfig
from sim.core.kinematics import euler_step, steer

C = GameConfig()
angles = st.floats(-20.0, 20.0, allow_nan=False)


def run(x, y, phi, v, omega, n, dt=0.01, arena=30.0):
    for _ in range(n):
        x, y, phi = euler_step(x, y, phi, v, omega, dt, arena)
    return x, y, phi


def test_straight_run_matches_the_line():
    phi = 0.3
    x, y, p = run(5.0, 5.0, phi, C.invader_speed, 0.0, 500)
    dist = 500 * 0.01 * C.invader_speed
    assert x == pytest.approx(5.0 + dist * math.cos(phi), abs=1e-10)
    assert y == pytest.approx(5.0 + dist * math.sin(phi), abs=1e-10)
    assert p == phi


def test_constant_turn_matches_the_arc():
    v, w, n, dt = C.guard_speed, 0.5, 600, 0.01
    x, y, phi = run(15.0, 15.0, 0.0, v, w, n)
    # The explicit-Euler sum, in closed form ...
    ex = 15.0 + sum(dt * v * math.cos(k * dt * w) for k in range(n))
    ey = 15.0 + sum(dt * v * math.sin(k * dt * w) for k in range(n))
    assert (x, y) == (pytest.approx(ex, abs=1e-9), pytest.approx(ey, abs=1e-9))
    assert phi == pytest.approx(n * dt * w, abs=1e-12)
    # ... and the continuous arc of radius v / w, which Euler follows to O(v dt).
    t = n * dt
    ax = 15.0 + v / w * math.sin(w * t)
    ay = 15.0 + v / w * (1.0 - math.cos(w * t))
    assert math.hypot(x - ax, y - ay) < v * dt


def test_position_uses_the_heading_at_the_start_of_the_step():
    x, y, phi = euler_step(10.0, 10.0, 0.0, 1.0, 0.5, 0.01, 30.0)
    assert y == 10.0  # sin(0) = 0: the turn acts only from the next step
    assert x == 10.01
    assert phi == 0.005


@pytest.mark.parametrize(
    "x, y, phi",
    [(0.0, 10.0, math.pi), (30.0, 10.0, 0.0), (10.0, 0.0, -math.pi / 2), (10.0, 30.0, 1.5)],
)
def test_border_rule_keeps_position_and_turns(x, y, phi):
    nx, ny, nphi = euler_step(x, y, phi, 1.5, -0.5, 0.01, 30.0)
    assert (nx, ny) == (x, y)
    assert nphi == phi - 0.005


def test_a_player_driven_at_the_wall_stays_inside():
    x, _, _ = run(29.0, 15.0, 0.0, C.guard_speed, 0.0, 2000)
    assert 0.0 <= x <= 30.0 and x > 29.9


@given(angles, angles)
def test_turn_command_is_one_of_three_values(desired, phi):
    omega = steer(desired, phi, C.max_turn_rate, C.dt)
    assert omega in (-0.5, 0.0, 0.5)
    assert abs(omega) <= 0.5


@given(angles, angles)
def test_steering_turns_the_short_way(desired, phi):
    err = math.atan2(math.sin(desired - phi), math.cos(desired - phi))
    omega = steer(desired, phi, 0.5, 0.01)
    if err > 0.0025 + 1e-9:
        assert omega == 0.5
    elif err < -0.0025 - 1e-9:
        assert omega == -0.5
    elif abs(err) < 0.0025 - 1e-9:
        assert omega == 0.0
