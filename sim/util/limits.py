"""How big anything a user asks for may be: one place for every size and noise limit.

The library, the command line, the study files and the environments all check against these,
so a typo (``--runs 1000000000``, ``replicates = 1e9``, ``--position-noise 1e308``) is refused
in one line before anything runs instead of exhausting memory or overflowing.
"""

from __future__ import annotations

import math

MAX_RUNS = 1000
"""Independent simulations of one training run [-]."""
MAX_EPOCHS = 100_000
"""Epochs of one simulation [-] (400 in the paper)."""
MAX_GAMES = 100_000
"""Games of one evaluation or one online session [-]."""
MAX_REPLICATES = 1000
"""Replicate sessions of one aggregate, or replicates of one study [-]."""
MAX_CELLS = 100_000
"""Cells of one study, all replicates counted [-]."""
MAX_SEED = 2**63 - 1
"""Largest root seed [-]."""
MAX_POSITION_NOISE = 1.0
"""Largest tracker position noise or start placement error, std [m] (the arena is 8.3 m)."""
MAX_HEADING_NOISE = math.pi
"""Largest tracker heading noise or start heading error, std [rad]."""
