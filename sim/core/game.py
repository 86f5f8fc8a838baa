"""The game runner: two policies on any backend, under the rules of docs/rules.md §1.

This is the readable, per-step Python loop. Training uses the compiled whole-game loop in
:mod:`learning.kernels.pair`; a test keeps the two identical.
"""

from __future__ import annotations

import numpy as np

from sim.core.backend import Backend
from sim.core.policies import Policy, Pose
from sim.core.record import TRAJECTORY_COLUMNS, GameRecord
from sim.core.rules import OUTCOME_NAMES, RUNNING, outcome_after_step, payoff


def play_game(
    backend: Backend,
    invader: Policy,
    guard: Policy,
    invader_start: Pose,
    guard_start: Pose,
) -> GameRecord:
    """Play one game to termination and return its record.

    Both policies choose from the same observed state; the backend advances both players one
    control period; the rules are checked on the true poses after every step (docs/rules.md §1).
    """
    p = backend.config.kernel()
    obs = backend.reset(invader_start, guard_start)
    invader.reset()
    guard.reset()
    poses = [(*obs.truth.invader, *obs.truth.guard)]
    commands = []
    steps = 0
    code = RUNNING
    # The hot loop of every physics game: plain locals, nothing allocated per step but the
    # two logged tuples (scripts/bench/physics.py measures what it adds to the physics).
    command_i, command_g = invader.command, guard.command
    observe_i, observe_g = invader.observe, guard.observe
    while code == RUNNING:
        seen = obs.seen
        w_i = command_i(seen)
        w_g = command_g(seen)
        commands.append((w_i, w_g))
        nxt = backend.step(w_i, w_g)
        steps += 1
        (ix, iy, iphi), (gx, gy, gphi) = nxt.truth
        code = outcome_after_step(ix, iy, gx, gy, steps, nxt.contact, p)
        done = code != RUNNING
        observe_i(seen, nxt.seen, done)
        observe_g(seen, nxt.seen, done)
        poses.append((ix, iy, iphi, gx, gy, gphi))
        obs = nxt
    # Row k: the pose at step k and the commands applied from it; the last row has none.
    trajectory = np.full((steps + 1, len(TRAJECTORY_COLUMNS)), np.nan)
    trajectory[:, :6] = poses
    trajectory[:-1, 6:] = commands  # a game always plays at least one step
    final = obs.truth.invader
    return GameRecord(
        trajectory=trajectory,
        outcome=OUTCOME_NAMES[code],
        payoff=payoff(final.x, final.y, p),
        steps=steps,
        dt=p.dt,
    )


def game_streams(
    root: np.random.SeedSequence, k: int
) -> tuple[np.random.Generator, np.random.Generator]:
    """The invader's and the world's generators of game ``k`` of a set of games from ``root``.

    Child ``k`` of ``root``, split in two: a game's draws do not depend on the games before
    it, so games may be played in any order or process and give the same bits.
    """
    child = np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, k))
    invader, world = child.spawn(2)
    return np.random.Generator(np.random.PCG64(invader)), np.random.Generator(
        np.random.PCG64(world)
    )
