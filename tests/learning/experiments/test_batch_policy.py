"""A batched-game policy judged in the league: a policy that heads for T is the straight invader."""

from __future__ import annotations

import numpy as np
import pytest

from learning.experiments.judge.batch_policy import batch_payoffs, league_with
from learning.experiments.judge.league import regret, start_set
from sim.util.validate import ConfigError


def heads_for_t(obs: np.ndarray) -> np.ndarray:
    """Each invader's heading to T (its observation's bearing), unit-scaled."""
    theta = obs[..., 0].astype(np.float64)
    return (np.where(theta > np.pi, theta - 2 * np.pi, theta) / np.pi).astype(np.float32)


@pytest.mark.parametrize("teams", ["1v1", "2v2"])
def test_a_policy_that_heads_for_t_plays_the_straight_row(teams):
    starts = start_set("arena", teams)[:20]
    league = league_with("mine", "invader", heads_for_t, starts, "arena")
    mine, straight = league.index("invader", "mine"), league.index("invader", "straight")
    np.testing.assert_allclose(league.payoffs[mine], league.payoffs[straight], atol=1e-6)
    assert (league.outcomes[mine] == league.outcomes[straight]).all()
    r = regret(league, "invader", "mine", "optimal")["to_best_analytic"]
    assert r["n"] == 20 and r["mean"] >= 0.0  # straight is one of the analytic invaders


def test_a_guard_policy_gets_a_column_and_bad_starts_are_refused():
    starts = start_set("arena", "2v2")[:6]
    league = league_with("mine", "guard", lambda o: np.zeros(o.shape[:2], np.float32), starts,
                         "arena", hold=25)  # fmt: skip
    assert league.payoffs.shape == (3, 4, 6)
    assert regret(league, "guard", "mine", "ne")["to_best_analytic"]["n"] == 6
    with pytest.raises(ConfigError, match="starts: the start set is empty"):
        batch_payoffs(np.zeros_like, "invader", "optimal", [])
