"""The top-down GIF renderer: headless, atomic, one frame per interval plus the final one."""

import numpy as np
import pytest
from PIL import Image

from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.core.record import GameRecord
from sim.physics import PhysicsBackend, PhysicsParams, WetPatch
from sim.physics.view import record_gif

C = GameConfig()


def short_record(record: GameRecord, steps: int) -> GameRecord:
    return GameRecord(
        trajectory=record.trajectory[: steps + 1],
        outcome=record.outcome,
        payoff=record.payoff,
        steps=steps,
        dt=record.dt,
    )


def kinematic_ne_game() -> GameRecord:
    ne, optimal = FixedInvader(C, "ne"), Guard(C, "optimal")
    return play_game(KinematicBackend(C), ne, optimal, Pose(5, 5, 0), Pose(5, 25, 0))


def test_gif_of_a_kinematic_game(tmp_path):
    full = kinematic_ne_game()
    record = short_record(full, 95)
    out = tmp_path / "game.gif"
    params = PhysicsParams(patches=(WetPatch(10.0, 5.0, 16.0, 12.0),))
    frames = record_gif(record, out, C, params, fps=10, size=96)
    assert frames == 11  # t = 0, 0.1, ..., 0.9 s, then the final row at 0.95 s
    with Image.open(out) as gif:
        assert gif.size == (96, 96)
        assert gif.n_frames == frames
        assert gif.info["loop"] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["game.gif"]  # no temp file left


def test_gif_of_a_physics_game_shows_both_robots_in_their_colours(tmp_path):
    with PhysicsBackend(C, PhysicsParams.ideal(), rng=np.random.default_rng(0)) as backend:
        record = play_game(
            backend, FixedInvader(C, "ne"), Guard(C, "optimal"), Pose(5, 5, 0), Pose(5, 25, 0)
        )
    out = tmp_path / "physics.gif"
    record_gif(short_record(record, 20), out, C, fps=10, size=128, speedup=2.0)
    with Image.open(out) as gif:
        rgb = np.asarray(gif.convert("RGB"), dtype=int)
    red = (rgb[..., 0] > 150) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
    blue = (rgb[..., 2] > 150) & (rgb[..., 0] < 80)
    assert red.sum() > 5 and blue.sum() > 5  # invader red, guard blue


def test_bad_render_settings(tmp_path):
    record = kinematic_ne_game()
    with pytest.raises(ValueError, match="fps"):
        record_gif(short_record(record, 5), tmp_path / "x.gif", fps=0)


def test_gif_caption_and_colour_key_sit_in_a_strip_above_the_arena(tmp_path):
    from sim.physics.view import CAPTION_EM, TRAIL_RGB

    out = tmp_path / "game.gif"
    record_gif(short_record(kinematic_ne_game(), 30), out, C, fps=10, size=240)
    with Image.open(out) as gif:
        gif.seek(gif.n_frames - 1)
        rgb = np.asarray(gif.convert("RGB"), dtype=int)
    font = max(10, round(240 * CAPTION_EM))
    strip = rgb[: 2 * round(1.3 * font) + 6]
    for colour in TRAIL_RGB.values():  # both swatches of the key, in the strip
        near = np.abs(strip - np.array(colour)).sum(axis=2) < 60
        assert near.sum() >= (font // 2) ** 2
    dark = (strip.sum(axis=2) < 200).sum()
    assert dark > 50  # the caption's text
    assert (strip == 255).all(axis=2).mean() > 0.6  # on white, not on the floor or the wall


def test_gif_of_a_team_game_draws_every_player_in_its_team_colour(tmp_path):
    from dataclasses import replace

    from sim.physics.view import TopDownView
    from sim.team.game import play_team_game
    from sim.team.rules import TeamConfig

    def colours(rgb):
        red = (rgb[..., 0] > 150) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
        blue = (rgb[..., 2] > 150) & (rgb[..., 0] < 80)
        return red.sum(), blue.sum()

    one, team = TopDownView(C, None, 128), TopDownView(C, None, 128, teams=(2, 3))
    try:
        red_1, blue_1 = colours(one.frame_poses([(5, 5, 0), (5, 25, 0)]))
        poses = [(5, 5, 0), (15, 5, 0), (5, 25, 0), (15, 25, 0), (25, 25, 0)]
        red_2, blue_3 = colours(team.frame_poses(poses))
    finally:
        one.close()
        team.close()
    assert red_1 > 5 and blue_1 > 5
    assert 1.6 * red_1 < red_2 < 2.4 * red_1 and 2.4 * blue_1 < blue_3 < 3.6 * blue_1
    full = play_team_game(TeamConfig("2v3"))
    record = replace(full, trajectory=full.trajectory[:21], steps=20)
    out = tmp_path / "team.gif"
    assert record_gif(record, out, C, fps=10, size=96) == 3  # t = 0, 0.1 s, then 0.2 s
    with Image.open(out) as gif:
        assert gif.n_frames == 3 and gif.size == (96, 96)
