"""The learners, and above them training, the experiments and the command line.

The learners: fuzzy partitions and rules (:mod:`learning.fuzzy`), fuzzy Q-learning
(:mod:`learning.fql`), the fuzzy actor-critic (:mod:`learning.facl`), the learning guard
(:mod:`learning.guard`) and their table files (:mod:`learning.qtable`). Their compiled
whole-game loops are :mod:`learning.kernels`, the train-test loop of paper Algorithm 2
:mod:`learning.train`. :mod:`learning.experiments` runs studies of them (evaluation, the
league, online sessions, TOML studies, searches, the paper's report) and :mod:`learning.cli`
is ``territory``.
"""

from __future__ import annotations

from pathlib import Path

import sim
from sim.util.jit import key_cache_by

key_cache_by(Path(sim.__file__).resolve().parent, Path(__file__).resolve().parent)
