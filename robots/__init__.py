"""Robot descriptions (URDF) shipped as package data, and where to find them."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

HUSKY = "husky"
"""The Husky-like skid-steer robot of the physics backend (docs/rules.md §4)."""


def urdf_path(name: str = HUSKY) -> Path:
    """Path of the packaged ``robots/urdf/<name>.urdf`` (it need not exist; loading checks)."""
    return Path(str(resources.files(__name__).joinpath("urdf", f"{name}.urdf")))
