"""The learner, and above it the experiments and the command line.

The learner: fuzzy partitions and rules (:mod:`learning.fuzzy`), fuzzy Q-learning
(:mod:`learning.fql`), its compiled whole-game loop (:mod:`learning.kernel`), Q-table files
(:mod:`learning.qtable`) and the train-test loop of paper Algorithm 2
(:mod:`learning.training`). :mod:`learning.experiments` runs studies of it (evaluation, online
sessions, replicates, TOML studies, reproduce) and :mod:`learning.cli` is ``territory``.
"""

from __future__ import annotations

from pathlib import Path

import sim
from sim.jit import key_cache_by

key_cache_by(Path(sim.__file__).resolve().parent, Path(__file__).resolve().parent)
