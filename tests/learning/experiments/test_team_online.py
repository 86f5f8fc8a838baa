"""Team online sessions: exact resume, and a 3v2 session's files."""

import json

import numpy as np
import pytest
from session_files import Interrupt, interrupt_after, without_wall

from learning.experiments.online.config import SessionConfig
from learning.experiments.online.session import run_session
from learning.fuzzy import default_rule_base
from learning.kernels.team import CompiledTeamLearning
from learning.train.team import team_test_starts
from sim.core.config import GameConfig
from sim.core.policies import GUARD_OPTIMAL
from sim.util.validate import ConfigError


@pytest.mark.parametrize("learner", ["fql", "facl"])
def test_a_team_session_resumes_exactly(tmp_path, learner):
    extra = {} if learner == "fql" else {"learner": "facl"}
    # Games of at most 6 s (600 steps): resume is what is checked, not the level.
    short = GameConfig(time_limit=6.0)
    cfg = SessionConfig(
        guard="optimal", backend="kinematic", games=3, seed=4, teams="3v2", game=short, **extra
    )
    whole = run_session(cfg, tmp_path / "whole")
    out = tmp_path / "cut"
    with pytest.raises(Interrupt):
        run_session(cfg, out, progress=interrupt_after(2))
    resumed = run_session(cfg, out, resume=True)
    assert resumed.q.tobytes() == whole.q.tobytes() and np.any(whole.q != 0.0)
    if learner == "facl":
        assert resumed.critic.tobytes() == whole.critic.tobytes()
    assert without_wall(out / "games.csv") == without_wall(whole.out / "games.csv")
    head = (out / "games.csv").read_text().splitlines()[:2]
    assert head[0].split(",")[2:4] == ["outcome", "reached"]
    assert len(head[1].split(",")[2].split()) == 3  # every invader's outcome
    summary = json.loads((out / "summary.json").read_text())
    assert summary["teams"] == "3v2" and summary["games_played"] == 3


def test_a_team_session_game_is_the_compiled_team_game(tmp_path):
    # The session plays step by step through the team backend; its first game is the
    # compiled loop's from the same tables, factors and generator.
    cfg = SessionConfig(guard="optimal", backend="kinematic", games=1, seed=5, teams="2v1")
    result = run_session(cfg, tmp_path / "s")
    rb = default_rule_base()
    q = np.zeros((rb.n_rules, rb.n_actions))
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(5).spawn(3)[0]))
    rec = CompiledTeamLearning(rb).play(
        GUARD_OPTIMAL, *team_test_starts("2v1"), (q,), cfg.factors(0), rng
    )
    assert result.log[0]["payoff"] == rec.team_payoff and result.log[0]["steps"] == rec.steps
    assert q.tobytes() == result.q.tobytes()


def test_team_sessions_take_team_guards_only():
    with pytest.raises(ConfigError, match="guard"):
        SessionConfig(guard="sleepy", backend="kinematic", teams="2v2")
    # The radius-aware guard team is a team guard.
    assert SessionConfig(guard="optimal-r", backend="kinematic", teams="2v2").guard == "optimal-r"
    assert "teams" not in SessionConfig().to_dict()
