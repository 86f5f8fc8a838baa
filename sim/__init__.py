"""The guarding-a-territory game: rules, players, backends (kinematic and physics)."""

from __future__ import annotations

from pathlib import Path

from sim.util.jit import key_cache_by

key_cache_by(Path(__file__).resolve().parent)
