"""The compiled whole-game loop and the plain per-step Python runner play identical games."""

import numpy as np
import pytest

from learning.fql import FQLConfig, FQLInvader
from learning.fuzzy import default_rule_base
from learning.kernels.pair import CompiledGames
from learning.train.config import TrainingConfig
from learning.train.run import run_simulation
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import GUARDS, INVADER_FQL, Guard, Pose

C = GameConfig()
RB = default_rule_base()


@pytest.mark.parametrize("guard", sorted(GUARDS))
@pytest.mark.parametrize("defuzz", ["arithmetic", "circular"])
@pytest.mark.parametrize("compiled_steps", [False, True])
def test_a_seeded_training_game_is_identical(guard, defuzz, compiled_steps):
    factors = FQLConfig(defuzz=defuzz).factors(0)
    i0, g0 = Pose(8.0, 10.0, 0.0), Pose(3.0, 24.0, 0.0)
    q_fast = np.zeros((225, 8))
    fast = CompiledGames(C).record(
        INVADER_FQL, GUARDS[guard], i0, g0, q_fast, factors, np.random.default_rng(7)
    )
    q_plain = np.zeros((225, 8))
    invader = FQLInvader(q_plain, RB, factors, C, np.random.default_rng(7), compiled=compiled_steps)
    plain = play_game(KinematicBackend(C), invader, Guard(C, guard), i0, g0)
    assert fast == plain
    assert fast.payoff == plain.payoff
    assert np.array_equal(q_fast, q_plain)
    assert np.count_nonzero(q_fast) > 0


def test_a_short_simulation_is_identical():
    config = TrainingConfig(guard="optimal", runs=1, epochs=3)
    seed = np.random.SeedSequence(3)
    fast = run_simulation(config, 0, seed, engine="compiled")
    plain = run_simulation(config, 0, seed, engine="plain")
    assert np.array_equal(fast.test_payoffs, plain.test_payoffs)
    assert np.array_equal(fast.q, plain.q)
    assert fast.steps == plain.steps
    assert fast.final_test == plain.final_test
