"""The project's scripts, by what they are for; each also runs as ``python scripts/DIR/NAME.py``.

Importable (``from scripts.bench import kinematic``) from the repository root, as the tests
import them (``pythonpath = ["."]`` in ``pyproject.toml``).
"""
