"""A motion-capture stand-in: the poses the robots' controllers see (docs/rules.md §4, paper 7).

The lab's OptiTrack samples every robot at about 100 Hz and serves the poses over the network,
a little late and a little noisy. :class:`Tracker` samples every robot once per control period,
adds Gaussian position and heading noise and hands each sample out ``latency`` control periods
later. It works in metres and radians; the backend converts to game units.
"""

from __future__ import annotations

from dataclasses import dataclass
from operator import add

import numpy as np

from sim.util.limits import MAX_HEADING_NOISE, MAX_POSITION_NOISE
from sim.util.validate import check_choice, check_int, check_number

MAX_LATENCY = 100
"""Longest tracker delay [control periods] (1 s at 100 Hz)."""
FILTERS = ("none", "kalman")
"""The state estimators a tracker's fixes can pass through (:attr:`TrackerParams.filter`)."""
MAX_FILTER_ACCELERATION = 100.0
"""Largest acceleration std a filter may assume [m/s^2]."""
MAX_FILTER_TURN_ACCELERATION = 1000.0
"""Largest angular acceleration std a filter may assume [rad/s^2]."""
NOISE_BLOCK = 1024
"""Control periods of noise drawn from the generator at a time (one call, not one per step)."""


@dataclass(frozen=True)
class TrackerParams:
    """Noise and delay of the tracker. Defaults: a well-set-up optical motion-capture lab."""

    position_noise: float = 0.001
    """Standard deviation of the Gaussian noise on x and y [m]. OptiTrack rigid bodies jitter
    by well under a millimetre; 1 mm adds marker-fit and calibration error."""
    heading_noise: float = 0.005
    """Standard deviation of the Gaussian noise on the heading [rad] (about 0.3 degrees: the
    markers of a 1 m body a few mm off give a few mrad)."""
    latency: int = 1
    """Delay of every sample in whole control periods [-]. One period (10 ms) covers camera
    exposure, solving and the network hop to the robot."""
    filter: str = "none"
    """What stands between the fixes and the players: ``none`` (the raw fixes, the paper's
    lab) or ``kalman`` (:class:`sim.physics.estimator.PoseFilter`)."""
    filter_position_noise: float | None = None
    """The position noise the filter assumes, std [m]; ``None``: ``position_noise``."""
    filter_heading_noise: float | None = None
    """The heading noise the filter assumes, std [rad]; ``None``: ``heading_noise``."""
    filter_acceleration: float = 0.5
    """Std of the white acceleration the filter's motion model allows [m/s^2] (a robot at
    0.35 m/s turning at 0.5 rad/s accelerates by 0.18 m/s^2; starting, for a moment, by more)."""
    filter_turn_acceleration: float = 5.0
    """Std of the white angular acceleration the filter allows [rad/s^2] (the turn rate
    switches between -0.5, 0 and 0.5 rad/s within a few periods)."""

    def __post_init__(self) -> None:
        check_number("tracker.position_noise", self.position_noise, 0.0, MAX_POSITION_NOISE)
        check_number("tracker.heading_noise", self.heading_noise, 0.0, MAX_HEADING_NOISE)
        check_int("tracker.latency", self.latency, 0, MAX_LATENCY)
        check_choice("tracker.filter", self.filter, FILTERS)
        for name, high in (
            ("filter_position_noise", MAX_POSITION_NOISE),
            ("filter_heading_noise", MAX_HEADING_NOISE),
        ):
            if getattr(self, name) is not None:
                check_number(f"tracker.{name}", getattr(self, name), 0.0, high)
        check_number(
            "tracker.filter_acceleration", self.filter_acceleration, 0.0, MAX_FILTER_ACCELERATION
        )
        check_number(
            "tracker.filter_turn_acceleration",
            self.filter_turn_acceleration,
            0.0,
            MAX_FILTER_TURN_ACCELERATION,
        )


class Tracker:
    """Samples every robot's pose each control period; returns noisy, delayed samples.

    A pose vector holds ``(x, y, phi)`` [m, rad] of each of ``robots`` robots in turn: for the
    two-player game ``[ix, iy, iphi, gx, gy, gphi]``; in a team game the invaders then the
    guards. All noise comes from ``rng``, in blocks of :data:`NOISE_BLOCK` periods of
    ``3 robots`` draws each; with zero noise the generator is not used. A tracker of two
    robots draws exactly what the two-player game always drew.
    """

    def __init__(self, params: TrackerParams, rng: np.random.Generator, robots: int = 2) -> None:
        self.params = params
        self._rng = rng
        self.robots = robots
        """How many robots a pose vector holds [-]."""
        self._scale = np.array(
            [params.position_noise, params.position_noise, params.heading_noise] * robots
        )
        self._noisy = bool(np.any(self._scale > 0.0))
        self._noise: list[list[float]] = []
        self._next = NOISE_BLOCK
        # Ring of the last latency + 1 samples; slot _head holds the newest.
        self._ring: list[tuple[float, ...]] = []
        self._head = 0

    def reset(self, pose: tuple[float, ...]) -> tuple[float, ...]:
        """Start a game at ``pose``: the robots have stood there while the tracker ran.

        The delay line is filled with independent noisy samples of the standing pose (what a
        real tracker would have been sending); returns the sample seen now.
        """
        self._next = NOISE_BLOCK  # a new game draws fresh noise blocks
        self._ring = [self._measure(pose) for _ in range(self.params.latency + 1)]
        self._head = 0
        return self._ring[(self._head + 1) % len(self._ring)]

    def sample(self, pose: tuple[float, ...]) -> tuple[float, ...]:
        """Record the true ``pose`` of this period; return the one seen now (``latency`` old)."""
        ring = self._ring
        self._head = (self._head + 1) % len(ring)
        ring[self._head] = self._measure(pose)
        return ring[(self._head + 1) % len(ring)]

    def _measure(self, pose: tuple[float, ...]) -> tuple[float, ...]:
        if not self._noisy:
            return tuple(pose)
        if self._next == NOISE_BLOCK:
            # Python floats: the per-step sums below stay cheap scalar arithmetic.
            shape = (NOISE_BLOCK, len(self._scale))
            self._noise = (self._rng.standard_normal(shape) * self._scale).tolist()
            self._next = 0
        n = self._noise[self._next]
        self._next += 1
        if self.robots != 2:
            return tuple(map(add, pose, n))
        return (
            pose[0] + n[0],
            pose[1] + n[1],
            pose[2] + n[2],
            pose[3] + n[3],
            pose[4] + n[4],
            pose[5] + n[5],
        )
