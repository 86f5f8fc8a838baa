"""Team training: 1v1 through the team path is today's training, and the team's starts."""

from dataclasses import replace

import numpy as np
import pytest

from learning.presets import preset
from learning.train.config import TrainingConfig
from learning.train.run import run_simulation, simulation_seeds
from learning.train.team import run_team_simulation
from sim.core.starts import TrainingRegion


@pytest.mark.parametrize("name", ["paper", "improved"])
def test_a_1v1_team_simulation_is_todays_simulation(name):
    config = preset(name, runs=1, epochs=3, seed=7)
    seed = simulation_seeds(config)[0]
    today = run_simulation(config, 0, seed)
    team = run_team_simulation(config, 0, simulation_seeds(config)[0], as_pair=True)
    assert np.array_equal(today.test_payoffs, team.test_payoffs)
    assert np.array_equal(today.test_outcomes, team.test_outcomes)
    assert np.array_equal(today.q, team.q) and today.steps == team.steps
    if today.critic is not None:
        assert np.array_equal(today.critic, team.critic)
    for name in ("first_test", "final_test"):
        a, b = getattr(today, name), getattr(team, name)
        assert (a.outcome, a.payoff, a.steps) == (b.outcome, b.payoff, b.steps)
        assert np.array_equal(a.trajectory, b.trajectory, equal_nan=True)


def test_1v1_team_starts_are_the_1v1_draws_and_teams_stand_apart():
    region = TrainingRegion()
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    inv, grd = region.draw_team(a, 1, 1)
    i, g = region.draw(b)
    assert tuple(inv[0]) == tuple(i) and tuple(grd[0]) == tuple(g)
    # Overlapping regions: a guard drawn within 2 of an invader is drawn again.
    tight = TrainingRegion((0.0, 4.0), (0.0, 4.0), (0.0, 4.0), (0.0, 4.0))
    inv, grd = tight.draw_team(np.random.default_rng(0), 3, 2)
    gaps = np.hypot(inv[:, None, 0] - grd[None, :, 0], inv[:, None, 1] - grd[None, :, 1])
    assert np.all(gaps > 2.0) and np.all((inv[:, :2] >= 0) & (inv[:, :2] <= 4))


def test_a_team_config_keeps_1v1_files_and_round_trips():
    config = TrainingConfig()
    assert "teams" not in config.to_dict()
    team = replace(config, teams="3v2")
    assert TrainingConfig.from_dict(team.to_dict()) == team


def test_a_stored_team_simulation_loads_back_exactly(tmp_path):
    from learning.experiments.runs.train import load_simulations, store_simulation

    config = preset("paper", teams="2v1", runs=1, epochs=2, seed=3)
    sim = run_simulation(config, 0, simulation_seeds(config)[0])
    store_simulation(tmp_path, sim)
    back = load_simulations(tmp_path, config)[0]
    assert np.array_equal(back.q, sim.q) and np.array_equal(back.test_outcomes, sim.test_outcomes)
    for name in ("first_test", "final_test"):
        a, b = getattr(sim, name), getattr(back, name)
        assert (a.outcomes, a.payoffs, a.invader_steps, a.steps) == (
            b.outcomes, b.payoffs, b.invader_steps, b.steps,
        )  # fmt: skip
        assert np.array_equal(a.trajectory, b.trajectory, equal_nan=True)
