"""One simulation of a training run (Algorithm 2): its learning curve, final table, test games.

Its own module so that the two-player training (:mod:`learning.training`) and the team
training (:mod:`learning.team_training`) both build it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.record import GameRecord
from sim.team_game import TeamRecord


@dataclass
class SimulationResult:
    """One simulation: its learning curve, its final table and two recorded test games."""

    index: int
    test_payoffs: np.ndarray
    """Test payoff after each epoch [units]."""
    test_outcomes: np.ndarray
    """Outcome code of each test game (a team game: how many invaders reached)."""
    q: np.ndarray
    """Final table: FQL's Q-table, or the actor-critic's actor (a heading per rule [rad])."""
    first_test: GameRecord | TeamRecord
    """The test game of the first epoch (paper Fig. 8/12; a team run's is a team record)."""
    final_test: GameRecord | TeamRecord
    """The test game of the last epoch (paper Fig. 9/13)."""
    steps: int
    """Control steps played, training and test [-]."""
    critic: np.ndarray | None = None
    """The actor-critic's final critic (None for FQL)."""
