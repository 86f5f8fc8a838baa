"""The FQL step: action choice, a hand-computed update, reward and decay (paper eqs. 4-13)."""

import math

import numpy as np
import pytest
from scipy import stats

from learning.fql import (
    ARITHMETIC,
    CIRCULAR,
    FQLConfig,
    LearningSchedule,
    StepFactors,
    defuzzify,
    fql_act,
    fql_learn,
    new_workspace,
    select_actions,
    top_up,
)
from learning.fuzzy import default_rule_base
from sim.core.config import GameConfig
from sim.core.inputs import reward
from sim.util.validate import ConfigError

RB = default_rule_base()
P = GameConfig().kernel()


def test_decay_schedule_values():
    s = LearningSchedule()
    assert s.at(0) == (0.1, 0.9, 0.3)
    alpha, gamma, eps = s.at(10)
    assert alpha == pytest.approx(0.1 * 0.99**10)
    assert gamma == pytest.approx(0.9 * 0.92**10)
    assert eps == pytest.approx(0.3 * 0.95**10)
    assert s.at(399)[0] == pytest.approx(0.0018132, rel=1e-4)


@pytest.mark.parametrize("field", ["alpha_decay", "gamma_decay", "epsilon_decay"])
@pytest.mark.parametrize("value", [0.0, 1.5, -0.1, math.nan])
def test_decay_outside_range_is_refused(field, value):
    with pytest.raises(ConfigError, match=field):
        LearningSchedule(**{field: value})


def test_reward_eq_12():
    # Closer to the territory by 0.1, the guard closer by 0.05: 2 * 0.1 - 1 * 0.05.
    assert reward(10.0, 9.9, 5.0, 4.95, 2.0, 1.0) == pytest.approx(0.15)


def test_zero_table_acts_uniformly_at_random():
    q = np.zeros((RB.n_rules, RB.n_actions))
    ws = new_workspace()
    rng = np.random.default_rng(12345)
    counts = np.zeros(8, dtype=int)
    ws.idx[:8] = np.arange(8)
    for _ in range(2000):
        top_up(rng, ws)
        select_actions(q, 8, 0.0, ws)
        np.add.at(counts, ws.act[:8], 1)
    assert counts.sum() == 16000
    assert stats.chisquare(counts).pvalue > 0.01


def test_greedy_choice_and_exploration():
    q = np.zeros((RB.n_rules, RB.n_actions))
    q[3, 5] = 1.0
    ws = new_workspace()
    ws.idx[0] = 3
    rng = np.random.default_rng(0)
    picks = []
    for _ in range(4000):
        top_up(rng, ws)
        select_actions(q, 1, 0.3, ws)
        picks.append(ws.act[0])
    share = np.mean(np.array(picks) == 5)
    assert share == pytest.approx(0.7 + 0.3 / 8, abs=0.03)  # greedy + random hits


def test_defuzzification_modes():
    w = np.array([0.5, 0.5])
    act = np.array([0, 7])  # -3 pi / 4 and pi
    arith = defuzzify(w, act, 2, RB.actions, ARITHMETIC)
    assert arith == pytest.approx(math.pi / 8)
    circ = defuzzify(w, act, 2, RB.actions, CIRCULAR)
    assert circ == pytest.approx(-7 * math.pi / 8)  # the short way round


def test_one_hand_computed_update():
    """One step of Algorithm 1, eqs. (6)-(9), computed by hand."""
    q = np.zeros((RB.n_rules, RB.n_actions))
    # The state: invader at (5, 5), guard at (5, 25): theta = atan2(10, 15), d1 = 0, d2 = 20.
    theta = math.atan2(10.0, 15.0)
    upper = theta / (math.pi / 4)  # membership of SS; ZE gets 1 - upper
    rules = [(0 * 5 + 2) * 5 + 4, (1 * 5 + 2) * 5 + 4]  # (ZE|SS, d1 ZE, d2 LP)
    q[rules[0], 3] = 1.0  # greedy action 0 rad for ZE
    q[rules[1], 4] = 2.0  # greedy action pi/4 for SS
    f = StepFactors(alpha=0.1, gamma=0.9, epsilon=0.0, reward_k=2.0, reward_j=1.0, defuzz=0)
    ws = new_workspace()
    top_up(np.random.default_rng(0), ws)
    n, heading, q_taken = fql_act(q, RB, f, 5.0, 5.0, 5.0, 25.0, P, ws, -1)
    assert n == 2 and list(ws.idx[:2]) == rules and list(ws.act[:2]) == [3, 4]
    assert list(ws.w[:2]) == pytest.approx([1 - upper, upper])
    assert heading == pytest.approx(upper * math.pi / 4)  # eq. (4)
    assert q_taken == pytest.approx((1 - upper) * 1.0 + upper * 2.0)  # eq. (6)
    # Next state, chosen so that only rules we know fire: a made-up but legal position.
    r = 0.3
    fql_learn(q, RB, f, ws, n, q_taken, r, 5.5, 5.0, 5.0, 25.0, False, P)
    theta1 = math.atan2(10.0, 14.5)
    up1 = theta1 / (math.pi / 4)
    d1 = -0.5  # guard x - invader x: ZE with 0.95, SN with 0.05
    q_star = (1 - up1) * 0.95 * 1.0 + up1 * 0.95 * 2.0 + 0.0  # SN rules are zero rows
    assert d1 < 0
    td = r + 0.9 * q_star - q_taken  # eq. (8)
    assert q[rules[0], 3] == pytest.approx(1.0 + 0.1 * td * (1 - upper))  # eq. (9)
    assert q[rules[1], 4] == pytest.approx(2.0 + 0.1 * td * upper)
    assert np.count_nonzero(q) == 2


def test_terminal_step_uses_zero_future_value():
    q = np.ones((RB.n_rules, RB.n_actions))
    f = StepFactors(0.5, 0.9, 0.0, 2.0, 1.0, 0)
    ws = new_workspace()
    top_up(np.random.default_rng(0), ws)
    n, _, q_taken = fql_act(q, RB, f, 5.0, 5.0, 5.0, 25.0, P, ws, -1)
    assert q_taken == pytest.approx(1.0)
    fql_learn(q, RB, f, ws, n, q_taken, 0.0, 5.0, 5.0, 5.0, 25.0, True, P)
    # E = 0 + 0 - 1: every fired entry drops by alpha * phi.
    assert q[ws.idx[0], ws.act[0]] == pytest.approx(1.0 - 0.5 * ws.w[0])


def test_config_rejects_unknown_defuzz():
    with pytest.raises(ConfigError, match="defuzz"):
        FQLConfig(defuzz="median")
