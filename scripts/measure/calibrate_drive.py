"""Calibrate the wheel-separation multiplier: the yaw rate the robot really reaches.

Commands 0.5 rad/s at the invader's and the guard's forward speed (0.35 and 0.42 m/s) on the
default floor, for a range of multipliers ``s``, and prints the yaw rate reached and its error.
Then searches a fine grid for the ``s`` with the smallest worst-case error at both speeds and
compares it with the engine's shipped default (``sim.physics.params.CALIBRATED_SEPARATION``);
the default must bring both within 5 %.

    python scripts/measure/calibrate_drive.py [--floor-friction 0.8] [--substeps N] \
        [--fine-step 0.01]
    python scripts/measure/calibrate_drive.py --engine mujoco    # the MuJoCo robots' multiplier
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import add_markdown, number_in, positive_int, print_fenced, script_parser
from sim.core.config import GameConfig
from sim.physics import UNCALIBRATED_WHEEL_SEPARATION, PhysicsParams
from sim.physics.calibration import measure_turn
from sim.physics.params import CALIBRATED_SEPARATION, FRICTION_RANGE

OMEGA = 0.5
"""Commanded turn rate [rad/s] (the game's only non-zero magnitude)."""
TOLERANCE = 0.05
"""Allowed relative yaw-rate error of the shipped default [-]."""
COARSE = (1.0, 1.25, 1.5, 1.75, 1.875, 2.0, 2.25, 2.5)
"""Multipliers of the printed table (1.0 uncalibrated, 1.875 Husky's stock value)."""


def speeds(config: GameConfig) -> tuple[float, float]:
    """The invader's and the guard's forward speeds [m/s]."""
    from sim.core.config import METRES_PER_UNIT

    return config.invader_speed * METRES_PER_UNIT, config.guard_speed * METRES_PER_UNIT


def table(params: PhysicsParams, separations, config: GameConfig) -> list[list[float]]:
    """Rows ``[s, yaw at v_I, error, yaw at v_G, error]`` [-, rad/s, -, rad/s, -]."""
    rows = []
    for s in separations:
        row = [s]
        for v in speeds(config):
            m = measure_turn(v, OMEGA, s, params, config)
            row += [m.yaw_rate, m.error]
        rows.append(row)
    return rows


def best_separation(params: PhysicsParams, config: GameConfig, step: float) -> tuple[float, float]:
    """The ``s`` (on a grid of ``step``) with the smallest worst error, and that error [-]."""
    coarse = table(params, (1.5, 2.5), config)
    # Yaw rate is close to proportional to s: interpolate, then scan a fine grid around it.
    yaw = [np.mean([r[1], r[3]]) for r in coarse]
    guess = 1.5 + (OMEGA - yaw[0]) * (2.5 - 1.5) / (yaw[1] - yaw[0])
    grid = np.round(np.arange(guess - 5 * step, guess + 5.5 * step, step) / step) * step
    rows = table(params, grid, config)
    worst = [max(abs(r[2]), abs(r[4])) for r in rows]
    k = int(np.argmin(worst))
    return float(rows[k][0]), worst[k]


def _print(rows, speeds_mps) -> None:
    vi, vg = speeds_mps
    left, right = f"yaw @ {vi:.2f} m/s", f"yaw @ {vg:.2f} m/s"
    print(f"{'s':>6s}  {left:>16s} {'error':>8s}  {right:>16s} {'error':>8s}")
    for s, y1, e1, y2, e2 in rows:
        print(f"{s:6.3f}  {y1:16.4f} {e1 * 100:7.2f}%  {y2:16.4f} {e2 * 100:7.2f}%")


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--floor-friction",
        type=number_in(*FRICTION_RANGE),
        default=PhysicsParams().floor_friction,
        help="floor friction coefficient the drive is calibrated on",
    )
    parser.add_argument(
        "--substeps",
        type=positive_int,
        default=PhysicsParams().substeps,
        help="physics substeps per 10 ms control step",
    )
    parser.add_argument(
        "--fine-step",
        type=number_in(0.0, 1.0, low_open=True),
        default=0.01,
        help="grid step of the search for the wheel-separation multiplier",
    )
    parser.add_argument(
        "--engine",
        choices=["pybullet", "mujoco"],
        default="pybullet",
        help="the physics engine calibrated (its shipped default is compared)",
    )
    add_markdown(parser)
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    print_fenced(_measure, args)


def _measure(args: argparse.Namespace) -> None:
    config = GameConfig()
    params = PhysicsParams.ideal(
        floor_friction=args.floor_friction, substeps=args.substeps, engine=args.engine
    )
    print(
        f"yaw rate reached for a {OMEGA} rad/s command on {args.engine}; floor friction "
        f"{params.floor_friction}, {params.substeps} substeps"
    )
    _print(table(params, COARSE, config), speeds(config))
    best, worst = best_separation(params, config, args.fine_step)
    print(f"best multiplier on a {args.fine_step} grid: s = {best:.3f}", end=" ")
    print(f"(worst error {worst * 100:.2f}%)")
    shipped = CALIBRATED_SEPARATION[args.engine]
    rows = table(params, (UNCALIBRATED_WHEEL_SEPARATION, shipped), config)
    print("uncalibrated and shipped default:")
    _print(rows, speeds(config))
    default_worst = max(abs(rows[1][2]), abs(rows[1][4]))
    verdict = "within" if default_worst <= TOLERANCE else "OUTSIDE"
    print(
        f"shipped default s = {shipped} ({args.engine}): worst error {default_worst * 100:.2f}% "
        f"({verdict} {TOLERANCE * 100:.0f}%)"
    )


if __name__ == "__main__":
    main()
