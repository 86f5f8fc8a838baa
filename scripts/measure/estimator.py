"""What the Kalman filter does to the tracker's fixes: position, step and heading errors.

A robot drives at 0.35 m/s, straight for 3 s, then straight on or turning at 0.5 rad/s, seen
through a tracker with Gaussian position noise (default 2 cm) and a latency of whole control
periods; the filter (``--tracker-filter kalman``) estimates both robots from the fixes. Printed,
after 2 s of settling: the RMS error of the raw fixes and of the estimate, for the position
[mm], one control step's move (what the eq. 12 reward differences; a step is 3.5 mm) [mm] and
the heading [mrad]. ``tests/sim/physics/test_estimator.py`` asserts bounds on the same numbers.

    python scripts/measure/estimator.py [--noise 0.02] [--seed 0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from learning.cli.common import script_parser
from sim.physics import TrackerParams
from sim.physics.estimator import PoseFilter

DT = 0.01
"""Control period [s]."""
SPEED = 0.35
"""The invader's speed [m/s]."""
SETTLE = 200
"""Control steps left out of the errors while the filter settles (2 s) [-]."""


def drive(turn_rate: float, steps: int = 1500) -> np.ndarray:
    """True poses ``(x [m], y [m], phi [rad])`` at SPEED, turning at ``turn_rate`` [rad/s] from
    step 300 on."""
    x = y = phi = 0.0
    poses = []
    for k in range(steps):
        poses.append((x, y, phi))
        x += SPEED * math.cos(phi) * DT
        y += SPEED * math.sin(phi) * DT
        phi += turn_rate * DT if k >= 300 else 0.0
    return np.array(poses)


def track(truth: np.ndarray, sigma: float, latency: int, seed: int = 0):
    """Both robots (the same path twice): ``(truth, fixes, estimates)``, each ``(steps, 6)``."""
    rng = np.random.default_rng(seed)
    both = np.hstack([truth, truth])
    late = np.vstack([np.repeat(both[:1], latency, axis=0), both[: len(both) - latency]])
    fixes = late + rng.standard_normal(both.shape) * np.array([sigma, sigma, 0.005] * 2)
    params = TrackerParams(position_noise=sigma, latency=latency, filter="kalman")
    f = PoseFilter(params, DT)
    estimates = [f.reset(tuple(fixes[0]))] + [f.update(tuple(z)) for z in fixes[1:]]
    return both, fixes, np.array(estimates)


def rms(a: np.ndarray) -> float:
    """Root mean square of every entry."""
    return float(np.sqrt(np.mean(a**2)))


def errors(turn_rate: float, latency: int, sigma: float = 0.02, seed: int = 0) -> dict[str, float]:
    """RMS errors of the raw fixes and of the estimate after settling [m, m, rad]."""
    truth, fixes, est = track(drive(turn_rate), sigma, latency, seed)
    s = slice(SETTLE, None)
    xy = [0, 1, 3, 4]

    def step(a: np.ndarray) -> float:
        return rms(np.diff(a[s][:, :2], axis=0) - np.diff(truth[s][:, :2], axis=0))

    return {
        "raw_position": rms(fixes[s][:, xy] - truth[s][:, xy]),
        "position": rms(est[s][:, xy] - truth[s][:, xy]),
        "raw_step": step(fixes),
        "step": step(est),
        "raw_heading": rms(fixes[s][:, 2] - truth[s][:, 2]),
        "heading": rms(est[s][:, 2] - truth[s][:, 2]),
    }


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--noise", type=float, default=0.02, help="tracker position noise, std [m]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the tracker noise")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    print(f"tracker position noise {1000 * args.noise:g} mm; RMS errors after 2 s, raw -> filtered")
    print("| path | latency | position [mm] | one step's move [mm] | heading [mrad] |")
    print("| --- | --- | --- | --- | --- |")
    for turn_rate in (0.0, 0.5):
        for latency in (0, 5):
            e = errors(turn_rate, latency, args.noise, args.seed)
            path = "straight" if turn_rate == 0.0 else f"turning {turn_rate} rad/s"
            print(
                f"| {path} | {latency} | {1000 * e['raw_position']:.1f} -> "
                f"{1000 * e['position']:.1f} | {1000 * e['raw_step']:.1f} -> "
                f"{1000 * e['step']:.2f} | {1000 * e['raw_heading']:.1f} -> "
                f"{1000 * e['heading']:.1f} |"
            )


if __name__ == "__main__":
    main()
