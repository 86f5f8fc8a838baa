"""The guarding-a-territory game: rules, players, backends (kinematic and physics).

``sim.make_batch`` (:func:`sim.envs.vector.make_batch`) builds the batched game: thousands of
games stepped in one compiled call, for deep and multi-agent RL.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sim.util.jit import key_cache_by

key_cache_by(Path(__file__).resolve().parent)


def __getattr__(name: str) -> Any:
    # Imported on first use: ``import sim`` stays light for the commands that play one game.
    if name == "make_batch":
        from sim.envs.vector import make_batch

        return make_batch
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
