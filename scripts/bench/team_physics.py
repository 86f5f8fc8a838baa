"""Speed of team games on the physics robots: real-time factor of 2v2 and 3v3, beside 1v1.

Each game runs end to end on one core with the physics backend's default parameters (tracker
noise and latency, start jitter, every robot's wheel controller): the NE invader team against
the assignment guards from the default team starts (docs/rules.md §6) through
:func:`sim.team.game.play_team_game` on :class:`sim.physics.PhysicsTeamBackend`, and, as the
baseline in the same process, the two-player game (the NE invader against the optimal guard,
(5, 5) vs (5, 25)) through :func:`sim.core.game.play_game` on :class:`sim.physics.PhysicsBackend`.
Every game is repeated from the same generator state (the same game, to the bit), in
alternating rounds; each figure is the best round. The real-time factor is game time / wall
time; the bare-stepping factor counts only ``stepSimulation``, timed within the same games
(the physics alone: no controller, tracker or rules could beat it), with its cost per robot
and control step; the pipeline / bare ratio (the median over the rounds) is what the rest
adds. Targets on one core: 2v2 >= 40, 3v3 >= 25. The machine may be shared: the load
average is printed beside the figures.

    python scripts/bench/team_physics.py [--rounds 3] [--seed 0] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import non_negative_int, positive_int, script_parser
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.physics import PhysicsBackend, PhysicsParams, PhysicsTeamBackend
from sim.team.game import play_team_game
from sim.team.rules import TeamConfig

SHAPES = ((2, 2), (3, 3))
"""The team games measured."""
TARGETS = {"2v2": 40.0, "3v3": 25.0}
"""Real-time factors to reach on one core [-]."""
I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)


class _Game:
    """One repeatable game: a backend kept across repeats, its generator re-seeded each time."""

    def __init__(self, label: str, config: GameConfig, params: PhysicsParams, seed: int):
        self.label = label
        self.config = config
        self.seed = seed
        self.bare = 0.0  # wall time of stepSimulation in the last game [s]
        rng = np.random.default_rng(seed)
        if label == "1v1":
            self.backend = PhysicsBackend(config, params, rng=rng)
        else:
            n, m = (int(k) for k in label.split("v"))
            self.backend = PhysicsTeamBackend(config, params, teams=(n, m), rng=rng)
        self._raw_step = self.backend.pb.stepSimulation

    def play(self, bare: bool = False) -> tuple[int, float]:
        """Play the game once; return ``(control steps, wall time [s])``.

        ``bare`` also times ``stepSimulation`` alone into :attr:`bare` (the timer's own cost,
        under 1 us a control step, well under 1 % of it, is then in the wall time).
        """
        b = self.backend
        b.rng.bit_generator.state = np.random.default_rng(self.seed).bit_generator.state
        raw, total = self._raw_step, [0.0]
        if bare:

            def timed(cid: int) -> None:
                start = time.perf_counter()
                raw(cid)
                total[0] += time.perf_counter() - start

            b._step_simulation = timed
        try:
            start = time.perf_counter()
            if self.label == "1v1":
                c = self.config
                steps = play_game(b, FixedInvader(c, "ne"), Guard(c, "optimal"), I0, G0).steps
            else:
                team = TeamConfig(self.label, game=self.config)
                steps = play_team_game(team, "ne", "optimal", backend=b).steps
            wall = time.perf_counter() - start
        finally:
            b._step_simulation = raw
        if bare:
            self.bare = total[0]
        return steps, wall

    def close(self) -> None:
        self.backend.close()


def run(
    rounds: int = 3, seed: int = 0, profile: bool = False, time_limit: float | None = None
) -> dict:
    """Measure every game ``rounds`` times (alternating); return the figures by label.

    ``time_limit`` [s] cuts every game short (the rules' default: 120 s, never reached here).
    """
    config = GameConfig() if time_limit is None else GameConfig(time_limit=time_limit)
    params = PhysicsParams()
    labels = ["1v1", *(f"{n}v{m}" for n, m in SHAPES)]
    games = {label: _Game(label, config, params, seed) for label in labels}
    try:
        for game in games.values():
            game.play()  # warm-up: the compiled team step, the URDF parse, the world build
        best: dict[str, dict] = {}
        for _ in range(rounds):
            for label, game in games.items():
                steps, wall = game.play(bare=True)
                row = best.setdefault(label, {"wall_s": wall, "bare_s": game.bare})
                row["steps"] = steps
                row["wall_s"] = min(row["wall_s"], wall)
                row["bare_s"] = min(row["bare_s"], game.bare)
                row.setdefault("ratios", []).append(wall / game.bare)
        profile_text = ""
        if profile:
            profiler = cProfile.Profile()
            profiler.enable()
            games[labels[-1]].play()
            profiler.disable()
            stream = _Text()
            pstats.Stats(profiler, stream=stream).sort_stats("tottime").print_stats(15)
            profile_text = stream.text
    finally:
        for game in games.values():
            game.close()
    out: dict = {"load": os.getloadavg()[0], "rounds": rounds, "profile": profile_text}
    for label, row in best.items():
        game_time = row["steps"] * config.dt
        out[label] = {
            "steps": row["steps"],
            "game_time_s": game_time,
            "wall_s": row["wall_s"],
            "rtf": game_time / row["wall_s"],
            "bare_rtf": game_time / row["bare_s"],
            "ratio": float(np.median(row["ratios"])),
            "us_per_step": row["wall_s"] / row["steps"] * 1e6,
            "bare_us_per_robot_step": row["bare_s"] / row["steps"] / _robots(label) * 1e6,
        }
    for label in TARGETS:
        out[label]["vs_1v1"] = out[label]["rtf"] / out["1v1"]["rtf"]
    return out


def _robots(label: str) -> int:
    n, m = (int(k) for k in label.split("v"))
    return n + m


class _Text:
    """A write-only text stream (pstats prints to it)."""

    def __init__(self) -> None:
        self.text = ""

    def write(self, s: str) -> int:
        self.text += s
        return len(s)


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--rounds", type=positive_int, default=3, help="alternating rounds (the best is kept)"
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of the games' noise and jitter"
    )
    parser.add_argument(
        "--profile", action="store_true", help="also print a cProfile top 15 of a 3v3 game"
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    f = run(args.rounds, args.seed, args.profile)
    print(
        "physics games, one core, default physics parameters (NE invaders vs optimal / "
        f"assignment guards; best of {f['rounds']} alternating rounds; 1-min load average "
        f"{f['load']:.2f}: on a shared machine every figure is low)"
    )
    print(
        f"  {'game':<6}{'steps':>7}{'us/step':>10}{'real-time factor':>18}"
        f"{'bare stepping':>15}{'bare us/robot':>15}{'pipeline / bare':>17}   target"
    )
    for label in ("1v1", *TARGETS):
        r = f[label]
        target = ""
        if label in TARGETS:
            verdict = "met" if r["rtf"] >= TARGETS[label] else "NOT met"
            target = f">= {TARGETS[label]:g}: {verdict} ({r['vs_1v1']:.2f} x the 1v1 factor)"
        else:
            target = "(baseline: the two-player backend)"
        print(
            f"  {label:<6}{r['steps']:>7}{r['us_per_step']:>10.1f}{r['rtf']:>18.1f}"
            f"{r['bare_rtf']:>15.1f}{r['bare_us_per_robot_step']:>15.1f}{r['ratio']:>17.3f}"
            f"   {target}"
        )
    if f["profile"]:
        print()
        print(f["profile"].rstrip())


if __name__ == "__main__":
    main()
