"""Measurements behind the physics backend's choices (written up in docs/physics.md).

1. Wheel collision shape: sphere vs cylinder tyres, step cost and drive behaviour.
2. Physics substeps per 10 ms control period: accuracy against a fine reference and cost.
3. Tyre compliance: how the four wheels share the load, rigid vs compliant contact.
4. Wheel inertia about the axle: how steadily the robot turns (Bullet's friction solver).
5. Constraint-solver iterations: effect on games and turns, and cost.

    python scripts/measure/physics.py [--part wheels|substeps|compliance|inertia|solver|all]
                                      [--repeats 3]

The runs have no tracker noise or start jitter (except where a table says so), so the only
differences are the ones being measured.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import add_markdown, positive_int, print_fenced, script_parser, timed
from robots import urdf_path
from robots.description import TYRE_COLLISION
from sim.core.backend import KinematicBackend
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.physics import PhysicsBackend, PhysicsParams, WetPatch
from sim.physics.calibration import measure_turn

I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)
REFERENCE_SUBSTEPS = 40
SPREAD_GAMES = 10


def cylinder_urdf(directory: str) -> str:
    """The packaged URDF with every tyre collision sphere replaced by a cylinder (axle y)."""
    tree = ET.parse(urdf_path())
    for collision in tree.getroot().iter("collision"):
        if collision.get("name") != TYRE_COLLISION:
            continue
        geometry = collision.find("geometry")
        sphere = geometry.find("sphere")
        radius = sphere.get("radius")
        geometry.remove(sphere)
        ET.SubElement(geometry, "cylinder", radius=radius, length="0.114")
        collision.find("origin").set("rpy", f"{math.pi / 2} 0 0")
    path = Path(directory) / "husky_cylinder_tyres.urdf"
    tree.write(path)
    return str(path)


def rigid_tyre_urdf(directory: str) -> str:
    """The packaged URDF without the tyres' contact stiffness and damping (rigid contact)."""
    tree = ET.parse(urdf_path())
    for contact in tree.getroot().iter("contact"):
        for tag in ("stiffness", "damping"):
            for element in contact.findall(tag):
                contact.remove(element)
    path = Path(directory) / "husky_rigid_tyres.urdf"
    tree.write(path)
    return str(path)


def inertia_urdf(directory: str, axle: float) -> str:
    """The packaged URDF with wheel inertia ``axle`` about the axle [kg m^2], ``axle/2`` across
    (or the bare wheel's 0.0197, whichever is larger)."""
    tree = ET.parse(urdf_path())
    across = max(0.019723, axle / 2)
    for link in tree.getroot().iter("link"):
        if link.get("name", "").endswith("_wheel"):
            link.find("inertial/inertia").attrib.update(
                ixx=str(across), iyy=str(axle), izz=str(across)
            )
    path = Path(directory) / f"husky_wheel_inertia_{axle}.urdf"
    tree.write(path)
    return str(path)


def wheel_inertia() -> None:
    print(
        "4. Wheel inertia about the axle: yaw rate [rad/s] for 0.5 rad/s at 0.35 m/s, "
        "mean over a revolution, and min/max of the 10 ms rate after 3 s"
    )
    columns = f"{'mean':>9s} {'min':>6s} {'max':>6s}"
    print(f"  {'':10s}  {'s = 1':^23s}  {'s = 2':^23s}")
    print(f"  {'I kg m^2':>10s}  {columns}  {columns}")
    with tempfile.TemporaryDirectory() as tmp:
        for axle in (0.034031, 0.3, 1.0, 3.0, 6.0):
            urdf = inertia_urdf(tmp, axle)
            cells = []
            for s in (1.0, 2.0):
                mean = measure_turn(0.35, 0.5, s, PhysicsParams.ideal(), urdf=urdf).yaw_rate
                low, high = _yaw_rate_range(s, urdf)
                cells.append(f"{mean:9.3f} {low:6.3f} {high:6.3f}")
            print(f"  {axle:10.3f}  " + "  ".join(cells))


def _yaw_rate_range(separation: float, urdf: str) -> tuple[float, float]:
    backend = _backend(PhysicsParams.ideal(wheel_separation=separation), urdf)
    try:
        backend.reset(Pose(15.0, 15.0, 0.0), Pose(3.0, 27.0, math.pi / 2))
        phi = [backend.step(0.5, 0.0).truth.invader.phi for _ in range(1600)]
        rate = np.diff(phi[300:]) / 0.01
        return float(rate.min()), float(rate.max())
    finally:
        backend.close()


def solver(repeats: int) -> None:
    print("5. Constraint-solver iterations per physics step (2 substeps)")
    print(
        f"  {'iterations':>10s} {'payoff NE/opt':>13s} {'payoff NE/irr':>13s} "
        f"{'yaw s=2':>8s} {'stepSim us':>10s}"
    )
    for iterations in (3, 5, 10, 20, 50):
        params = PhysicsParams.ideal(solver_iterations=iterations)
        payoffs = [_closed_loop_payoff(params, guard) for guard in ("optimal", "irrational")]
        yaw = measure_turn(0.35, 0.5, 2.0, params).yaw_rate
        cost = min(_bare_step_cost(params, 500) for _ in range(repeats)) / params.substeps
        print(
            f"  {iterations:10d} {payoffs[0]:13.4f} {payoffs[1]:13.4f} {yaw:8.4f} "
            f"{timed(cost * 1e6, 10, 1)}"
        )


def compliance() -> None:
    print(
        "3. Tyre compliance: wheel loads [N] driving straight at 0.35 m/s from rest at x = 12, "
        "onto a wet patch from x = 16"
    )
    print(
        f"  {'contact':10s} {'sd 0-1 s':>9s} {'sd 1-2 s':>9s} {'sd crossing':>12s} "
        f"{'floor load on patch':>20s} {'axle height mm':>15s}"
    )
    patch = WetPatch(16.0, 10.0, 22.0, 20.0, friction=0.3)
    with tempfile.TemporaryDirectory() as tmp:
        for name, urdf in (("rigid", rigid_tyre_urdf(tmp)), ("compliant", None)):
            backend = _backend(PhysicsParams.ideal(patches=(patch,)), urdf)
            try:
                backend.reset(Pose(12.0, 15.0, 0.0), Pose(3.0, 27.0, math.pi / 2))
                pb, client, world = backend.pb, backend.client, backend.world
                loads, floor = [], []
                for _ in range(500):
                    backend.step(0.0, 0.0)
                    row, on_floor = [0.0] * 4, 0.0
                    for c in pb.getContactPoints(bodyA=world.invader, physicsClientId=client):
                        row[c[3]] += c[9]
                        on_floor += c[9] if c[2] == world.floor else 0.0
                    loads.append(row)
                    floor.append(on_floor)
                z = pb.getBasePositionAndOrientation(world.invader, physicsClientId=client)[0][2]
            finally:
                backend.close()
            loads = np.array(loads)
            sd = [loads[a:b].std(axis=0).max() for a, b in ((0, 100), (100, 200), (200, 500))]
            print(
                f"  {name:10s} {sd[0]:9.1f} {sd[1]:9.1f} {sd[2]:12.1f} "
                f"{np.mean(floor[400:]):20.1f} {z * 1e3:15.2f}"
            )
    print(
        "  sd: largest standard deviation of one wheel's load (mean 122.6 N); crossing: 2-5 s,\n"
        "  the wheels climb the patch's 1 mm edge; floor load: what the floor under the film "
        "still carries (last second)."
    )


def _backend(params: PhysicsParams, urdf: str | None = None) -> PhysicsBackend:
    return PhysicsBackend(GameConfig(), params, rng=np.random.default_rng(0), urdf=urdf)


def _replay(params: PhysicsParams, commands: np.ndarray, urdf: str | None = None):
    """Poses [m, rad] after each control step, contact flags, and the time per step [s]."""
    backend = _backend(params, urdf)
    try:
        backend.reset(I0, G0)
        poses = np.empty((len(commands), 6))
        contact = np.zeros(len(commands), dtype=bool)
        start = time.perf_counter()
        for k, (w_i, w_g) in enumerate(commands):
            obs = backend.step(w_i, w_g)
            poses[k] = (*obs.truth.invader, *obs.truth.guard)
            contact[k] = obs.contact
        elapsed = time.perf_counter() - start
    finally:
        backend.close()
    poses[:, [0, 1, 3, 4]] *= METRES_PER_UNIT
    return poses, contact, elapsed / len(commands)


def _bare_step_cost(params: PhysicsParams, steps: int, urdf: str | None = None) -> float:
    """Time per control step [s] of only ``stepSimulation`` in the same world, robots turning."""
    backend = _backend(params, urdf)
    try:
        backend.reset(I0, G0)
        backend.step(0.5, -0.5)  # both robots drive in circles, clear of walls and each other
        pb, client = backend.pb, backend.client
        start = time.perf_counter()
        for _ in range(steps * params.substeps):
            pb.stepSimulation(physicsClientId=client)
        return (time.perf_counter() - start) / steps
    finally:
        backend.close()


def _closed_loop_payoff(params: PhysicsParams, guard: str, seed: int = 0) -> float:
    """Payoff [units] of the NE invader against ``guard`` on the physics backend."""
    config = GameConfig()
    backend = PhysicsBackend(config, params, rng=np.random.default_rng(seed))
    try:
        invader = FixedInvader(config, "ne")
        return play_game(backend, invader, Guard(config, guard), I0, G0).payoff
    finally:
        backend.close()


def kinematic_game() -> np.ndarray:
    """The trajectory of the kinematic NE-vs-optimal game from the paper's start."""
    config = GameConfig()
    record = play_game(
        KinematicBackend(config), FixedInvader(config, "ne"), Guard(config, "optimal"), I0, G0
    )
    return record.trajectory


def wheels(repeats: int) -> None:
    print(
        f"1. Tyre collision shape ({PhysicsParams().substeps} substeps, default floor, "
        "both robots driving)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        shapes = {"sphere": None, "cylinder": cylinder_urdf(tmp)}
        straight = np.zeros((1000, 2))
        header = (
            f"{'shape':9s} {'stepSim us':>10s} {'speed m/s':>10s} {'speed sd':>9s} "
            f"{'drift rad':>9s} {'z sd mm':>8s} {'yaw s=1':>8s} {'yaw s=2':>8s} {'yaw sd':>7s}"
        )
        print(header)
        for name, urdf in shapes.items():
            params = PhysicsParams.ideal()
            cost = min(_bare_step_cost(params, 300, urdf) for _ in range(repeats))
            poses, _, _ = _replay(params, straight, urdf)
            step = np.hypot(*np.diff(poses[:, :2], axis=0).T) / 0.01
            speed, speed_sd = step[200:].mean(), step[200:].std()
            drift = poses[-1, 2] - poses[200, 2]
            z_sd = _height_jitter(params, urdf)
            yaw1 = measure_turn(0.35, 0.5, 1.0, params, urdf=urdf).yaw_rate
            yaw2 = measure_turn(0.35, 0.5, 2.0, params, urdf=urdf).yaw_rate
            yaw_sd = _yaw_rate_spread(params, urdf)
            print(
                f"{name:9s} {timed(cost / params.substeps * 1e6, 10, 1)} {speed:10.4f} "
                f"{speed_sd:9.4f} "
                f"{drift:9.4f} {z_sd * 1e3:8.3f} {yaw1:8.3f} {yaw2:8.3f} {yaw_sd:7.3f}"
            )
    print(
        "  stepSim us: one physics step; speed: invader's centre speed on a straight run "
        "(command 0.35 m/s);\n  drift: heading change on it over 8 s; z sd: chassis height "
        "jitter; yaw s=1, s=2: yaw rate for\n  0.5 rad/s at multiplier 1 and 2; yaw sd: "
        "spread of the 10 ms yaw rate in a steady turn (s=2)."
    )


def _height_jitter(params: PhysicsParams, urdf: str | None) -> float:
    backend = _backend(params, urdf)
    try:
        backend.reset(I0, G0)
        pb, client = backend.pb, backend.client
        z = []
        for k in range(600):
            backend.step(0.0, 0.0)
            if k >= 200:
                pose = pb.getBasePositionAndOrientation(
                    backend.world.invader, physicsClientId=client
                )
                z.append(pose[0][2])
        return float(np.std(z))
    finally:
        backend.close()


def _yaw_rate_spread(params: PhysicsParams, urdf: str | None) -> float:
    backend = _backend(replace(params, wheel_separation=2.0), urdf)
    try:
        backend.reset(Pose(15.0, 15.0, 0.0), Pose(27.0, 27.0, 0.0))
        phi = [backend.step(0.5, 0.0).truth.invader.phi for _ in range(500)]
        return float(np.std(np.diff(phi[200:]) / 0.01))
    finally:
        backend.close()


def substeps(repeats: int) -> None:
    game = kinematic_game()
    commands = game[:-1, 6:8]
    n_steps = len(commands)
    print(
        f"2. Substeps per control period: open-loop replay of the kinematic NE-vs-optimal game's "
        f"{n_steps} commands\n   (both robots, compared until they first touch), against a "
        f"{REFERENCE_SUBSTEPS}-substep reference"
    )
    reference, touch, _ = _replay(PhysicsParams.ideal(substeps=REFERENCE_SUBSTEPS), commands)
    # Compare up to the robots' first contact: a collision amplifies any difference.
    end = int(np.argmax(touch)) if touch.any() else len(commands)
    reference = reference[:end]
    kinematic = game[1 : end + 1, :6].copy()
    kinematic[:, [0, 1, 3, 4]] *= METRES_PER_UNIT
    print(
        f"{'substeps':>8s} {'physics Hz':>10s} {'max pos err mm':>14s} "
        f"{'max heading err mrad':>20s} {'payoff NE/opt':>13s} {'payoff NE/irr':>13s} "
        f"{'backend us/step':>15s} {'stepSim us/step':>15s} {'RTF physics only':>16s}"
    )
    for n in (1, 2, 3, 4, 5, 8, 10, 20, REFERENCE_SUBSTEPS):
        params = PhysicsParams.ideal(substeps=n)
        runs = [_replay(params, commands) for _ in range(repeats)]
        poses = runs[0][0][:end]
        cost = min(r[2] for r in runs)
        bare = min(_bare_step_cost(params, 500) for _ in range(repeats))
        pos = np.hypot(
            poses[:, [0, 3]] - reference[:, [0, 3]], poses[:, [1, 4]] - reference[:, [1, 4]]
        )
        heading = np.abs(poses[:, [2, 5]] - reference[:, [2, 5]])
        payoffs = [_closed_loop_payoff(params, guard) for guard in ("optimal", "irrational")]
        print(
            f"{n:8d} {100 * n:10d} {pos.max() * 1e3:14.2f} {heading.max() * 1e3:20.2f} "
            f"{payoffs[0]:13.4f} {payoffs[1]:13.4f} {timed(cost * 1e6, 15)} "
            f"{timed(bare * 1e6, 15)} {timed(0.01 / cost, 16)}"
        )
    model = np.hypot(
        reference[:, [0, 3]] - kinematic[:, [0, 3]], reference[:, [1, 4]] - kinematic[:, [1, 4]]
    )
    print("   physics (reference) vs kinematic model: max position difference", end=" ")
    print(f"{model.max() * 1e3:.0f} mm")
    print(
        f"   with the default tracker noise and start jitter, {SPREAD_GAMES} seeds: "
        "payoff mean +- sd (NE invader)"
    )
    for n in (1, 2, 4, 10):
        cells = []
        for guard in ("optimal", "irrational"):
            payoffs = [
                _closed_loop_payoff(PhysicsParams(substeps=n), guard, seed)
                for seed in range(SPREAD_GAMES)
            ]
            cells.append(f"vs {guard} {np.mean(payoffs):.3f} +- {np.std(payoffs, ddof=1):.3f}")
        print(f"   {n:2d} substeps: " + ",  ".join(cells))


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--part",
        choices=("wheels", "substeps", "compliance", "inertia", "solver", "all"),
        default="all",
        help="which measurement to run (docs/physics.md has a section for each)",
    )
    parser.add_argument(
        "--repeats", type=positive_int, default=3, help="timing repeats (the best is kept)"
    )
    add_markdown(parser)
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    print_fenced(_measure, args)


def _measure(args: argparse.Namespace) -> None:
    if args.part in ("wheels", "all"):
        wheels(args.repeats)
    if args.part in ("substeps", "all"):
        substeps(args.repeats)
    if args.part in ("compliance", "all"):
        compliance()
    if args.part in ("inertia", "all"):
        wheel_inertia()
    if args.part in ("solver", "all"):
        solver(args.repeats)


if __name__ == "__main__":
    main()
