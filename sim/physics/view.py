"""A played game as a top-down animated GIF, rendered headlessly (``territory play --record``).

The game is replayed, not re-simulated: the arena and the robots (both players, or every
player of a team game) are built in a fresh PyBullet world (DIRECT mode, no display needed)
and posed from the record's true trajectory, frame by frame; PyBullet's software renderer
(TinyRenderer) draws each frame, Pillow adds the trails and, in a white strip above the arena,
a caption (the game time, then the outcome) and a colour key, and writes the GIF, atomically.
Any backend's record can be rendered.
"""

from __future__ import annotations

import math
import os

import numpy as np

from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.policies import GameState
from sim.physics import PhysicsParams
from sim.physics.pybullet.world import (
    build_team_world,
    import_pybullet,
    quiet_output,
    robot_description,
    yaw_quaternion,
)
from sim.util.atomic import atomic_path

CAMERA_HEIGHT = 25.0
"""Height of the virtual camera above the floor's centre [m]; high and narrow, so the view
is close to orthographic."""
MARGIN = 0.4
"""Floor shown beyond the walls' inner faces on each side [m]."""
TRAIL_RGB = {"invader": (200, 30, 25), "guard": (25, 75, 220)}
"""Trail colours (the chassis colours, darker); also the colour key's swatches."""
CAPTION_EM = 1 / 24
"""The caption's font size as a fraction of the GIF's side (15 px at 360 px; 10 px at least)."""


class TopDownView:
    """Top-down frames of the arena in a private PyBullet DIRECT client.

    ``physics`` (a :class:`sim.physics.PhysicsParams`) supplies the wet patches to draw;
    ``size`` is the image side [px]; ``urdf`` replaces the packaged robot; ``teams`` is
    ``(N, M)``, the invaders (red) and guards (blue) to draw. The world is built once; each
    frame only moves the robots. The GIFs and the environments' ``rgb_array`` frames are
    drawn by it.
    """

    def __init__(
        self,
        config: GameConfig,
        physics: PhysicsParams | None,
        size: int,
        urdf: str | os.PathLike[str] | None = None,
        teams: tuple[int, int] = (1, 1),
    ) -> None:
        self.size = size
        self._pb = pb = import_pybullet()
        self._robot = robot_description(urdf)
        n, m = teams
        with quiet_output():
            self._client = pb.connect(pb.DIRECT)
            start = ((1.0, 1.0, 0.0),)
            world = build_team_world(
                pb, self._client, config, physics or PhysicsParams(), self._robot,
                start * n, start * m,
            )  # fmt: skip
        self._bodies = (*world.invaders, *world.guards)
        self.view_matrix, self.projection = top_down_camera(pb, config.arena * METRES_PER_UNIT)

    def frame(self, truth: GameState) -> np.ndarray:
        """The arena with both robots at their true poses [units, rad], as RGB uint8."""
        return self.frame_poses((truth.invader, truth.guard))

    def frame_poses(self, poses) -> np.ndarray:
        """Every robot (invaders, then guards) at its pose ``(x, y, phi)`` [units, rad], RGB."""
        pb, cid, m = self._pb, self._client, METRES_PER_UNIT
        for body, pose in zip(self._bodies, poses, strict=True):
            pb.resetBasePositionAndOrientation(
                body,
                [pose[0] * m, pose[1] * m, self._robot.wheel_radius],
                yaw_quaternion(pose[2]),
                physicsClientId=cid,
            )
        _, _, rgba, _, _ = pb.getCameraImage(
            self.size,
            self.size,
            viewMatrix=self.view_matrix,
            projectionMatrix=self.projection,
            renderer=pb.ER_TINY_RENDERER,
            shadow=0,
            physicsClientId=cid,
        )
        image = np.reshape(np.asarray(rgba, dtype=np.uint8), (self.size, self.size, 4))
        return np.ascontiguousarray(image[:, :, :3])

    def close(self) -> None:
        """Disconnect the renderer's client (idempotent)."""
        if self._client >= 0:
            self._pb.disconnect(physicsClientId=self._client)
            self._client = -1


def record_gif(
    record,
    path: str | os.PathLike[str],
    config: GameConfig | None = None,
    params: PhysicsParams | None = None,
    *,
    fps: float = 10.0,
    size: int = 360,
    speedup: float = 1.0,
    trails: bool = True,
    urdf: str | os.PathLike[str] | None = None,
) -> int:
    """Render ``record`` top-down to the GIF ``path``; return the number of frames.

    ``record`` is a two-player :class:`sim.core.record.GameRecord` or a team game's
    :class:`sim.team.game.TeamRecord` (every player drawn, invaders red, guards blue).
    ``fps`` frames per second of animation, each ``speedup`` x ``1/fps`` seconds of game time
    apart; ``size`` the image side [px]; ``params`` supplies the wet patches to draw.
    Requires Pillow (installed with matplotlib).
    """
    from PIL import Image, ImageDraw

    if fps <= 0 or speedup <= 0 or size < 32:
        raise ValueError("record_gif: need fps > 0, speedup > 0 and size >= 32 px")
    config = config or GameConfig()
    traj = record.trajectory
    stride = max(1, round(speedup / (fps * record.dt)))
    rows = list(range(0, len(traj), stride))
    if rows[-1] != len(traj) - 1:
        rows.append(len(traj) - 1)  # always show the final position

    font_px = max(10, round(size * CAPTION_EM))
    strip = 2 * round(1.3 * font_px) + 6  # two caption lines and their margins [px]
    side = size - strip  # the arena view, centred under the strip, keeps the GIF square
    n, m = getattr(record, "n_invaders", 1), getattr(record, "n_guards", 1)
    if hasattr(record, "team_payoff"):
        final = f"team payoff {record.team_payoff:.2f}, {record.reached} / {n} reached"
    else:
        final = f"{record.outcome}, payoff {record.payoff:.2f}"
    view = TopDownView(config, params, side, urdf, (n, m))
    try:
        font = _font(font_px)
        u = METRES_PER_UNIT
        to_pixels = _projector(view.view_matrix, view.projection, side)
        offset = np.array([(size - side) // 2, strip])
        paths = [
            (to_pixels(traj[:, 3 * k] * u, traj[:, 3 * k + 1] * u) + offset,
             TRAIL_RGB["invader" if k < n else "guard"])
            for k in range(n + m)
        ]  # fmt: skip
        frames = []
        for row in rows:
            pose = traj[row]
            image = Image.new("RGB", (size, size), (255, 255, 255))
            poses = pose[: 3 * (n + m)].reshape(-1, 3)
            image.paste(Image.fromarray(view.frame_poses(poses)), tuple(int(v) for v in offset))
            draw = ImageDraw.Draw(image)
            if trails and row > 0:
                for trail, rgb in paths:
                    draw.line([tuple(p) for p in trail[: row + 1]], fill=rgb, width=2)
            caption = f"t = {row * record.dt:5.1f} s"
            if row == len(traj) - 1:
                caption += f"   {final}"
            draw.text((4, 3), caption, fill=(0, 0, 0), font=font)
            _colour_key(draw, (4, 3 + round(1.3 * font_px)), font_px, font)
            frames.append(image.convert("P", palette=Image.Palette.ADAPTIVE, colors=64))
    finally:
        view.close()

    durations = [round(1000 / fps)] * len(frames)
    durations[-1] = 2000  # hold the final frame
    with atomic_path(path, suffix=".gif") as tmp:
        frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:], duration=durations, loop=0
        )
    return len(frames)


def frames_gif(frames, path: str | os.PathLike[str], fps: float = 10.0) -> int:
    """Write RGB frames as the GIF ``path`` atomically; return how many were written.

    ``frames``: ``(h, w, 3)`` uint8 arrays, e.g. an environment's ``render()``; ``fps`` frames
    a second, the last held 2 s.
    """
    from PIL import Image

    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if not images or fps <= 0:
        raise ValueError("frames_gif: need at least one frame and fps > 0")
    images = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=64) for im in images]
    durations = [round(1000 / fps)] * len(images)
    durations[-1] = 2000
    with atomic_path(path, suffix=".gif") as tmp:
        images[0].save(
            tmp, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0
        )
    return len(images)


def _font(px: int):
    """Pillow's default font at ``px`` pixels (a scalable one from Pillow 10.1; else bitmap)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow < 10.1: one fixed bitmap font
        return ImageFont.load_default()


def _colour_key(draw, origin: tuple[int, int], px: int, font) -> None:
    """``[red] invader  [blue] guard`` from ``origin`` [px]: which robot is which colour."""
    x, y = origin
    for name, rgb in TRAIL_RGB.items():
        draw.rectangle([x, y + 1, x + px - 2, y + px - 1], fill=rgb)
        x += px + 3
        draw.text((x, y), name, fill=(0, 0, 0), font=font)
        x += round(draw.textlength(name, font=font)) + px


def top_down_camera(pb, side: float) -> tuple[list[float], list[float]]:
    """View and projection matrices looking straight down on a ``side`` [m] square floor.

    The camera of the GIFs and of the environments' frames: high and narrow, so close to
    orthographic, with the floor's far side (``+y``) at the top of the image.
    """
    centre = side / 2
    half = side / 2 + MARGIN
    fov = math.degrees(2 * math.atan(half / CAMERA_HEIGHT))
    view = pb.computeViewMatrix([centre, centre, CAMERA_HEIGHT], [centre, centre, 0.0], [0, 1, 0])
    projection = pb.computeProjectionMatrixFOV(fov, 1.0, CAMERA_HEIGHT - 2.0, CAMERA_HEIGHT + 1.0)
    return view, projection


def _projector(view, projection, size: int):
    # PyBullet's matrices are column-major 4 x 4 lists.
    transform = np.reshape(projection, (4, 4)).T @ np.reshape(view, (4, 4)).T

    def to_pixels(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        points = np.stack([x, y, np.zeros_like(x), np.ones_like(x)])
        clip = transform @ points
        ndc = clip[:2] / clip[3]
        return np.stack([(ndc[0] + 1) * size / 2, (1 - ndc[1]) * size / 2], axis=1)

    return to_pixels
