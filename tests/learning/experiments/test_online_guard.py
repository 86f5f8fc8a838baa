"""Online sessions with a learning guard (``learn="guard"``, ``"both"``): the guard learns
across games as by hand, an interrupted session resumes to the same bits, the guard's table
file, and the refusals (one line, exit 2). Kinematic backend except one short physics check."""

import json
import re

import numpy as np
import pytest
from session_files import Interrupt, interrupt_after, without_wall

from learning.experiments.infra.checkpoint import load_checkpoint
from learning.experiments.online.config import ONLINE_PRESETS, SessionConfig
from learning.experiments.online.outputs import CHECKPOINT, GUARD_TABLE, QTABLE
from learning.experiments.online.session import run_session
from learning.fuzzy import default_rule_base
from learning.guard import FQLGuard
from learning.qtable import QTableError, load_qtable
from sim.core.backend import KinematicBackend
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Pose
from sim.util.validate import ConfigError

ONLINE = ["online", "--backend", "kinematic", "--games", "2"]


def session(learn, learner="fql", **changes):
    invader = ONLINE_PRESETS["improved"] if learner == "facl" else {"learner": "fql"}
    settings = invader if learn == "both" else {"learner": learner}
    return SessionConfig(
        **{"backend": "kinematic", "games": 4, "seed": 3, "learn": learn, **settings, **changes}
    )


def tables_bytes(result):
    return [t.tobytes() for t in (result.q, result.critic, *result.guard) if t is not None]


def test_the_guard_learns_across_games_as_two_games_by_hand(tmp_path):
    cfg = session("guard", games=2)
    one = run_session(session("guard", games=1), tmp_path / "one")
    two = run_session(cfg, tmp_path / "two")
    assert one.q is None and two.critic is None
    assert one.guard[0].any() and not np.array_equal(one.guard[0], two.guard[0])

    # By hand: the world's stream (child 1) jitters the starts, the guard's (child 3) explores.
    children = np.random.SeedSequence(cfg.seed).spawn(4)
    world_rng = np.random.Generator(np.random.PCG64(children[1]))
    guard_rng = np.random.Generator(np.random.PCG64(children[3]))
    game, rb = GameConfig(), default_rule_base()
    q = np.zeros((rb.n_rules, rb.n_actions))
    pos = cfg.physics.start_position_jitter / METRES_PER_UNIT
    sigma = np.array([pos, pos, cfg.physics.start_heading_jitter] * 2)
    backend = KinematicBackend(game)
    payoffs = []
    for j, reference in enumerate((one, two)):
        start = np.array([5.0, 5.0, 0.0, 5.0, 25.0, 0.0]) + world_rng.standard_normal(6) * sigma
        guard = FQLGuard(q, rb, cfg.guard_fql.factors(j), game, guard_rng, "relative")
        record = play_game(backend, FixedInvader(game, "ne"), guard, Pose(*start[:3]),
                           Pose(*start[3:]))  # fmt: skip
        payoffs.append(record.payoff)
        assert np.array_equal(q, reference.guard[0]), f"after game {j + 1}"
    assert payoffs == list(two.payoffs)
    # games.csv's factors are the guard's: the paper's schedule per game.
    assert [row["alpha"] for row in two.log] == [0.1, 0.1 * 0.99]


def test_an_actor_critic_guard_moves_off_the_irrational_guard(tmp_path):
    result = run_session(session("guard", "facl", games=3, invader="straight"), tmp_path / "s")
    actor, critic = result.guard
    assert actor.any() and critic.any()  # the zero actor (the irrational guard) has learned
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["learn"] == "guard" and summary["invader"] == "straight"
    assert summary["benchmark"] == "optimal guard vs the straight invader"
    assert summary["ne_payoff"] != pytest.approx(3.9762474329310216)  # not the NE invader's
    assert "qtable.npz" not in summary["files"] and not (tmp_path / "s" / QTABLE).exists()


@pytest.mark.parametrize(
    "learn, learner", [("guard", "fql"), ("guard", "facl"), ("both", "fql"), ("both", "facl")]
)
def test_interrupted_and_resumed_gives_the_uninterrupted_session(tmp_path, learn, learner):
    cfg = session(learn, learner)
    whole = run_session(cfg, tmp_path / "whole")
    with pytest.raises(Interrupt):
        run_session(cfg, tmp_path / "parts", progress=interrupt_after(2))
    state, arrays = load_checkpoint(tmp_path / "parts" / CHECKPOINT)
    assert state["games_done"] == 2 and "guard" in state["rng"] and "guard_q" in arrays
    parts = run_session(cfg, tmp_path / "parts", resume=True)
    assert tables_bytes(parts) == tables_bytes(whole)
    assert len(tables_bytes(whole)) == {"guard": 1, "both": 2}[learn] * (
        2 if learner == "facl" else 1
    )
    csv_whole = without_wall(tmp_path / "whole" / "games.csv")
    assert without_wall(tmp_path / "parts" / "games.csv") == csv_whole
    assert len(csv_whole) == 5 and len({row[1] for row in csv_whole[1:]}) > 1  # payoffs vary
    if learn == "both":
        assert "guard_" + ("alpha" if learner == "fql" else "sigma") in csv_whole[0]
    # The guard's table file: a guard's, the session's current tables.
    table = load_qtable(tmp_path / "parts" / GUARD_TABLE, role="guard")
    assert table.learner == learner and table.meta["frame"] == "relative"
    first = table.q if learner == "fql" else table.actor
    assert first.tobytes() == whole.guard[0].tobytes()
    with pytest.raises(QTableError, match="a table of the guard, where one of the invader"):
        load_qtable(tmp_path / "parts" / GUARD_TABLE)
    assert (tmp_path / "parts" / QTABLE).exists() == (learn == "both")
    summary = json.loads((tmp_path / "parts" / "summary.json").read_text())
    assert summary["learn"] == learn and summary["games_played"] == 4


def test_a_physics_session_with_a_learning_guard_resumes_identically(tmp_path):
    pytest.importorskip("pybullet")
    cfg = session("guard", backend="physics", games=2)
    whole = run_session(cfg, tmp_path / "whole")
    with pytest.raises(Interrupt):
        run_session(cfg, tmp_path / "parts", progress=interrupt_after(1))
    parts = run_session(cfg, tmp_path / "parts", resume=True)
    assert whole.guard[0].any() and tables_bytes(parts) == tables_bytes(whole)
    assert without_wall(tmp_path / "parts" / "games.csv") == without_wall(
        tmp_path / "whole" / "games.csv"
    )


def test_a_resume_with_another_side_learning_is_refused(tmp_path):
    run_session(session("guard", games=1), tmp_path / "s")
    with pytest.raises(ConfigError, match="learn: checkpoint has 'guard', requested 'both'"):
        run_session(session("both", games=1), tmp_path / "s", resume=True)
    with pytest.raises(ConfigError, match="checkpoint has 'relative', requested 'global'"):
        run_session(session("guard", games=1, frame="global"), tmp_path / "s", resume=True)
    with pytest.raises(ConfigError, match="learn: checkpoint has 'guard', requested 'invader'"):
        run_session(session("invader", games=1), tmp_path / "s", resume=True)


def test_a_warm_start_from_a_guard_table(tmp_path):
    first = run_session(session("guard", "facl", games=1), tmp_path / "first")
    path = tmp_path / "first" / GUARD_TABLE
    warm = run_session(session("guard", "facl", games=1, guard_qtable_init=path), tmp_path / "w")
    fresh = run_session(session("guard", "facl", games=1), tmp_path / "fresh")
    # The same draws from another starting actor: another game, and the table it began from.
    assert warm.log[0]["payoff"] != fresh.log[0]["payoff"]
    assert not np.array_equal(warm.guard[0], fresh.guard[0])
    assert warm.summary["guard_qtable_init"] == str(path.resolve())
    with pytest.raises(ConfigError, match="made by the facl learner; the session's learner is fql"):
        session("guard", "fql", guard_qtable_init=path)
    invader_table = tmp_path / "inv"
    run_session(SessionConfig(backend="kinematic", games=1), invader_table)
    with pytest.raises(ConfigError, match="a table of the invader, where one of the guard"):
        session("guard", guard_qtable_init=invader_table / QTABLE)
    assert first.guard[0].any()


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"learn": "guard", "teams": "2v2"}, "learn: guard (a learning guard) only with teams 1v1"),
        ({"invader": "straight"}, "invader: only with learn guard or both"),
        ({"frame": "global"}, "frame: only with learn guard or both"),
        ({"learn": "both", "invader": "straight"}, "invader: only with learn guard"),
        ({"learn": "sideways"}, "learn"),
    ],
)
def test_bad_settings_are_named(changes, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        SessionConfig(backend="kinematic", **changes)


def test_the_command_line(tmp_path, run_cli):
    code, out, err = run_cli([*ONLINE, "--learn", "guard", "--learner", "facl",
                              "--out", tmp_path / "g"])  # fmt: skip
    assert code == 0, err
    assert "the guard learning vs the ne invader" in out and "actor-critic" in out
    assert (tmp_path / "g" / GUARD_TABLE).exists()
    code, out, err = run_cli([*ONLINE, "--learn", "both", "--out", tmp_path / "b"])
    assert code == 0, err
    assert "invader and guard both learning" in out
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["learn"] == "both"
    # A guard table warm-starts a guard; its learner and frame come with it.
    code, _, err = run_cli([*ONLINE, "--learn", "guard", "--guard-qtable-init",
                            tmp_path / "g" / GUARD_TABLE, "--out", tmp_path / "w"])  # fmt: skip
    assert code == 0, err
    assert json.loads((tmp_path / "w" / "session.json").read_text())["learner"] == "facl"
    code, _, err = run_cli([*ONLINE, "--learn", "both", "--out", tmp_path / "b", "--resume"])
    assert code == 0, err


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["--learn", "guard", "--teams", "2v2"],
            "--learn: guard (a learning guard) only with --teams 1v1",
        ),
        (
            ["--learn", "both", "--teams", "2v1"],
            "--learn: both (a learning guard) only with --teams 1v1",
        ),
        (
            ["--guard", "optimal", "--invader", "ne"],
            "--invader: only with --learn guard or --learn both",
        ),
        (
            ["--guard", "optimal", "--frame", "global"],
            "--frame: only with --learn guard or --learn both",
        ),
        (["--learn", "both", "--invader", "ne"], "--invader: only with --learn guard"),
        (["--learn", "guard", "--guard", "optimal"], "--guard: not with --learn guard"),
        (
            ["--learn", "guard", "--qtable-init", "x.npz"],
            "--qtable-init: the invader does not learn",
        ),
        (
            ["--learn", "guard", "--schedule", "finetune"],
            "--schedule: finetune only with --learn invader",
        ),
        (
            ["--learn", "guard", "--guard-qtable-init", "missing.npz"],
            "--guard-qtable-init: no such file",
        ),
        (
            ["--learn", "guard", "--learner", "fql", "--preset", "improved"],
            "--learner fql: the improved",
        ),
        (["--games", "2"], "--guard: required with --learn invader"),
    ],
)
def test_bad_command_lines_are_refused_in_one_line(tmp_path, run_cli, args, message):
    code, _, err = run_cli([*ONLINE, *args, "--out", tmp_path / "s"])
    assert code == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "s").exists()


def test_an_invader_table_as_the_guard_init_is_refused(tmp_path, run_cli):
    run_session(SessionConfig(backend="kinematic", games=1), tmp_path / "inv")
    args = ["--learn", "guard", "--guard-qtable-init", tmp_path / "inv" / QTABLE]
    code, _, err = run_cli([*ONLINE, *args, "--out", tmp_path / "s"])
    assert code == 2 and "--guard-qtable-init:" in err
    assert "a table of the invader, where one of the guard is expected" in err
    assert len(err.strip().splitlines()) == 1
