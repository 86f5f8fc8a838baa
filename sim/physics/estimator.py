"""A state estimator between the tracker and the players (``TrackerParams.filter = "kalman"``).

No real robot controller feeds raw motion-capture fixes to its policy: centimetre noise on a
robot that moves 3.5-4.2 mm per 10 ms control period swamps the step-to-step differences the
learner's reward is made of. :class:`PoseFilter` runs one constant-velocity Kalman filter per
coordinate of every robot (x, y and heading; state: the value and its rate) on the fixes the
tracker hands out, and reports the estimate of *now*: the filtered pose of the fix's time
carried ``latency`` control periods forward at the estimated rates. The players see that
estimate (their fuzzy inputs, steering rule and reward); the rules still judge the true poses.

The filter runs at its steady state: its gains are those of the discrete algebraic Riccati
equation of the model (white-noise acceleration of standard deviation ``filter_acceleration``
[m/s^2], ``filter_turn_acceleration`` [rad/s^2] on the heading; measurement noise the
tracker's, or the ``filter_*_noise`` given), computed once. A Kalman filter reaches that
state within a few dozen fixes; starting it there, from a robot at rest, costs only a short
transient and keeps the per-step cost to a few multiplications (the hot path of every physics
game). With no measurement noise the gains trust each fix fully, and with no latency the
estimate is the fix itself: the filtered game is then the raw game, to the bit.

It works in metres and radians, like the tracker. The robots' own commands are not used: one
estimate is what both players see, and neither knows the other's commands.
"""

from __future__ import annotations

import numpy as np

from sim.physics.tracker import TrackerParams


def steady_gains(noise: float, acceleration: float, dt: float) -> tuple[float, float]:
    """Kalman gains ``(value, rate)`` of a constant-velocity model at its steady state.

    ``noise`` is the measurement's standard deviation, ``acceleration`` that of the white
    acceleration driving the rate (units of the value per s^2), ``dt`` the period [s]. The rate
    gain is per period (the rate's correction is ``gain * innovation / dt``).
    """
    if noise <= 0.0:
        return 1.0, 1.0  # a perfect fix: take it, and its difference as the rate
    if acceleration <= 0.0:
        return 0.0, 0.0
    from scipy.linalg import solve_discrete_are  # scipy: only when a filter is built

    f = np.array([[1.0, dt], [0.0, 1.0]])
    h = np.array([[1.0, 0.0]])
    g = np.array([[0.5 * dt * dt], [dt]])
    q = acceleration**2 * (g @ g.T)
    r = np.array([[noise**2]])
    p = solve_discrete_are(f.T, h.T, q, r)  # the prior covariance at the steady state
    k = p @ h.T / float((h @ p @ h.T + r)[0, 0])
    return float(k[0, 0]), float(k[1, 0] * dt)


class PoseFilter:
    """Every robot's pose, estimated from fixes [m, rad].

    A pose vector is laid out as the tracker's: ``(x, y, phi)`` of each of ``robots`` robots
    (two-player game: ``[ix, iy, iphi, gx, gy, gphi]``).
    """

    def __init__(self, params: TrackerParams, dt: float, robots: int = 2) -> None:
        position_noise = (
            params.position_noise
            if params.filter_position_noise is None
            else params.filter_position_noise
        )
        heading_noise = (
            params.heading_noise
            if params.filter_heading_noise is None
            else params.filter_heading_noise
        )
        position = steady_gains(position_noise, params.filter_acceleration, dt)
        heading = steady_gains(heading_noise, params.filter_turn_acceleration, dt)
        self.gains = (position, position, heading) * robots
        """``(value gain, rate gain)`` of each coordinate."""
        self._lead = float(params.latency)  # periods the fixes are late
        self._value = [0.0] * (3 * robots)
        self._rate = [0.0] * (3 * robots)  # per period

    def reset(self, fix: tuple[float, ...]) -> tuple[float, ...]:
        """Start a game: the robots stand at ``fix`` (at rest); returns the estimate (the fix)."""
        self._value = list(fix)
        self._rate = [0.0] * len(self.gains)
        return tuple(fix)

    def update(self, fix: tuple[float, ...]) -> tuple[float, ...]:
        """Take the next fix; return the estimate of the poses now [m, rad]."""
        value, rate, lead = self._value, self._rate, self._lead
        out = []
        for i, ((a, b), z) in enumerate(zip(self.gains, fix, strict=True)):
            predicted = value[i] + rate[i]
            innovation = z - predicted
            # A perfect fix is taken as it is (predicted + innovation may differ in its last bit).
            value[i] = v = z if a == 1.0 else predicted + a * innovation
            rate[i] = r = rate[i] + b * innovation
            out.append(v + r * lead)
        return tuple(out)
