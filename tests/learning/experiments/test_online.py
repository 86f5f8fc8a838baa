"""Online learning sessions (paper 7.2): learning across games, kill-and-resume identity,
checkpoint integrity, refusals, bad input. Kinematic backend except one short physics check."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from session_files import Interrupt, interrupt_after, without_wall

from learning.experiments.infra.checkpoint import file_sha256, load_checkpoint
from learning.experiments.online.config import ONLINE_PRESETS, SessionConfig
from learning.experiments.online.outputs import CHECKPOINT, GAME_COLUMNS, OWN_FILES, session_summary
from learning.experiments.online.session import evaluate_qtable, load_session_config, run_session
from learning.fql import FQLInvader
from learning.fuzzy import RuleBase, default_rule_base
from learning.qtable import QTable, load_qtable, save_qtable
from sim.core.backend import KinematicBackend
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.game import play_game
from sim.core.policies import Guard, Pose
from sim.physics import PhysicsParams, TrackerParams, WetPatch
from sim.util.validate import ConfigError

ROOT = Path(__file__).resolve().parents[3]
KILL_GAMES = 70  # about 4 s of kinematic games: long enough to be killed mid-session


def kinematic(**changes):
    return SessionConfig(**{"backend": "kinematic", "games": 4, "seed": 11, **changes})


def assert_all_files_load(out):
    names = sorted(p.name for p in out.iterdir())
    assert not [n for n in names if n.startswith(".")], names  # no temp file left
    assert set(names) == set(OWN_FILES)
    state, _ = load_checkpoint(out / CHECKPOINT)
    load_qtable(out / "qtable.npz")
    for name in ("session.json", "summary.json"):
        json.loads((out / name).read_text())
    with open(out / "games.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == state["games_done"]
    assert all(len(row) == len(GAME_COLUMNS) and None not in row.values() for row in rows)
    for name in ("payoff_per_game.png", "last_game.png"):
        assert imread(out / name).ndim == 3


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """An uninterrupted 4-game kinematic session."""
    out = tmp_path_factory.mktemp("small") / "session"
    return run_session(kinematic(), out)


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    """An uninterrupted session of KILL_GAMES games (the kill test's reference)."""
    out = tmp_path_factory.mktemp("reference") / "session"
    return run_session(kinematic(games=KILL_GAMES, seed=7), out)


# -- learning across games ----------------------------------------------------------------------


def test_the_table_learns_across_games_as_two_games_by_hand(tmp_path):
    cfg = kinematic(games=2)
    one = run_session(kinematic(games=1), tmp_path / "one")
    two = run_session(cfg, tmp_path / "two")
    assert not np.array_equal(one.q, two.q)

    # By hand: the documented streams, jitter and factors, the plain (uncompiled) learner.
    invader_ss, world_ss, _ = np.random.SeedSequence(cfg.seed).spawn(3)
    invader_rng = np.random.Generator(np.random.PCG64(invader_ss))
    world_rng = np.random.Generator(np.random.PCG64(world_ss))
    game, rb = GameConfig(), default_rule_base()
    q = np.zeros((rb.n_rules, rb.n_actions))
    pos = cfg.physics.start_position_jitter / METRES_PER_UNIT
    sigma = np.array([pos, pos, cfg.physics.start_heading_jitter] * 2)
    backend = KinematicBackend(game)
    records = []
    for j in range(2):
        start = np.array([5.0, 5.0, 0.0, 5.0, 25.0, 0.0]) + world_rng.standard_normal(6) * sigma
        invader = FQLInvader(q, rb, cfg.fql.factors(j), game, invader_rng, compiled=False)
        records.append(
            play_game(backend, invader, Guard(game, "optimal"), Pose(*start[:3]), Pose(*start[3:]))
        )
        reference = one if j == 0 else two
        assert np.array_equal(q, reference.q), f"after game {j + 1}"
    assert [r.payoff for r in records] == list(two.payoffs)
    assert [row["alpha"] for row in two.log] == [0.1, 0.1 * 0.99]
    assert [row["epsilon"] for row in two.log] == [0.3, 0.3 * 0.95]
    assert two.last_game == records[-1]


def test_outputs_and_summary(small):
    out = small.out
    assert_all_files_load(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["games_played"] == 4 and summary["complete"]
    assert summary["last_n"] == 4
    assert summary["last_mean"] == pytest.approx(small.payoffs.mean())
    assert summary["ne_payoff"] == pytest.approx(3.9762474329310216)
    table = load_qtable(out / "qtable.npz")
    assert np.array_equal(table.q, small.q)
    assert table.meta["trained_by"] == "territory online" and table.meta["games"] == 4
    assert SessionConfig.from_dict(json.loads((out / "session.json").read_text())) == small.config
    assert load_session_config(out) == small.config


def test_summary_streaks_and_games_to_level():
    payoffs = [9.0, 8.0, 1.5, 1.0, 6.0, 1.9, 1.8, 1.7]
    log = [{"payoff": p, "outcome": "reached" if p <= 2 else "captured"} for p in payoffs]
    s = session_summary(kinematic(games=8), log, 0.0, 3.96, reference_level=4.7)
    assert s["reached"] == 5
    assert s["reached_streak_at_end"] == 3
    assert s["longest_reached_streak"] == 3
    assert s["last_n"] == 8 and s["last_std"] == pytest.approx(np.std(payoffs, ddof=1))
    assert s["reference_level"] == 4.7
    flat = [{"payoff": 4.0, "outcome": "captured"}] * 30
    assert session_summary(kinematic(games=30), flat, 0.0, 3.96)["games_to_final_level"] == 10


# -- nothing lost: kill and resume -------------------------------------------------------------


@pytest.mark.slow
def test_sigkill_mid_session_then_resume_gives_the_uninterrupted_result(tmp_path, long_reference):
    cfg = long_reference.config
    out = tmp_path / "killed"
    code = (
        "from pathlib import Path\n"
        "from learning.experiments.online.session import run_session\n"
        "from learning.experiments.online.config import SessionConfig\n"
        f"run_session(SessionConfig.from_dict({cfg.to_dict()!r}), Path({str(out)!r}))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    try:
        deadline = time.monotonic() + 60.0
        while proc.poll() is None and time.monotonic() < deadline:
            if (out / "games.csv").is_file():
                if len((out / "games.csv").read_text().splitlines()) > 10:
                    break
            time.sleep(0.02)
        assert proc.poll() is None, "the session ended before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    state, _ = load_checkpoint(out / CHECKPOINT)  # the commit point survived the kill
    assert 10 <= state["games_done"] < KILL_GAMES
    for name in ("qtable.npz", "games.csv", "session.json", "summary.json"):
        assert (out / name).is_file()
    load_qtable(out / "qtable.npz")

    resumed = run_session(cfg, out, resume=True)
    assert np.array_equal(resumed.q, long_reference.q)
    assert resumed.q.tobytes() == long_reference.q.tobytes()
    assert without_wall(out / "games.csv") == without_wall(long_reference.out / "games.csv")
    assert_all_files_load(out)


def test_interrupted_twice_in_process_then_resumed(tmp_path, small):
    out = tmp_path / "s"
    with pytest.raises(Interrupt):
        run_session(small.config, out, progress=interrupt_after(1))
    # What a kill during an atomic write leaves behind: the resume removes it.
    (out / ".checkpoint.npz.k1ll3d.npz").write_bytes(b"PK\x03\x04 half a zip")
    (out / ".games.csv.k1ll3d.csv").write_text("game,pay")
    with pytest.raises(Interrupt):
        run_session(small.config, out, resume=True, progress=interrupt_after(3))
    calls = []
    result = run_session(small.config, out, resume=True, progress=lambda *a: calls.append(a))
    assert [c[0] for c in calls] == [3, 4]
    assert calls[-1][2] == pytest.approx(small.payoffs.mean())
    assert result.q.tobytes() == small.q.tobytes()
    assert without_wall(out / "games.csv") == without_wall(small.out / "games.csv")
    # Resuming a complete session plays nothing and changes nothing.
    again = run_session(small.config, out, resume=True)
    assert again.q.tobytes() == small.q.tobytes() and len(again.log) == 4
    assert_all_files_load(out)


# -- refusals ----------------------------------------------------------------------------------


def copy_session(src, dst):
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).write_bytes(p.read_bytes())
    return dst


def test_a_corrupt_checkpoint_is_refused(tmp_path, small):
    out = copy_session(small.out, tmp_path / "s")
    data = bytearray((out / CHECKPOINT).read_bytes())
    mid = len(data) // 2
    data[mid : mid + 8] = bytes(b ^ 0xFF for b in data[mid : mid + 8])
    (out / CHECKPOINT).write_bytes(bytes(data))
    with pytest.raises(ConfigError, match="corrupt"):
        run_session(small.config, out, resume=True)


def test_a_checkpoint_whose_digest_does_not_match_is_refused(tmp_path, small):
    out = copy_session(small.out, tmp_path / "s")
    with np.load(out / CHECKPOINT) as f:
        entries = {k: np.array(f[k]) for k in f.files}
    entries["q"] = entries["q"] + 1e-12  # a well-formed zip with altered contents
    with open(out / CHECKPOINT, "wb") as fh:
        np.savez(fh, **entries)
    with pytest.raises(ConfigError, match="integrity check failed"):
        run_session(small.config, out, resume=True)


def test_a_truncated_checkpoint_is_refused(tmp_path, small):
    out = copy_session(small.out, tmp_path / "s")
    data = (out / CHECKPOINT).read_bytes()
    (out / CHECKPOINT).write_bytes(data[: len(data) // 3])
    with pytest.raises(ConfigError, match="truncated or corrupt"):
        run_session(small.config, out, resume=True)


def test_resume_with_other_settings_is_refused_naming_them(tmp_path, small):
    out = copy_session(small.out, tmp_path / "s")
    with pytest.raises(ConfigError, match=r"seed: checkpoint has 11, requested 12") as err:
        run_session(kinematic(seed=12, games=5), out, resume=True)
    assert "games: checkpoint has 4, requested 5" in str(err.value)
    tracker = PhysicsParams().tracker.__class__(latency=2)
    with pytest.raises(ConfigError, match=r"physics\.tracker\.latency"):
        run_session(kinematic(physics=PhysicsParams(tracker=tracker)), out, resume=True)


def test_resume_with_nothing_to_resume_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="nothing to resume"):
        run_session(kinematic(), tmp_path / "missing", resume=True)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="nothing to resume"):
        run_session(kinematic(), tmp_path / "empty", resume=True)


def test_a_new_session_never_overwrites_a_session(tmp_path, small):
    out = copy_session(small.out, tmp_path / "s")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(ConfigError, match=r"4 of 4 games.*resume"):
        run_session(small.config, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # Another directory with unrelated files is fine; the session's own names are not.
    other = tmp_path / "other"
    other.mkdir()
    (other / "games.csv").write_text("mine\n")
    with pytest.raises(ConfigError, match="another directory"):
        run_session(small.config, other)
    assert (other / "games.csv").read_text() == "mine\n"


# -- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize("games", [0, -3, 1.5, True, "10", 10**9])
def test_games_must_be_a_positive_integer(games):
    with pytest.raises(ConfigError, match=r"games: must be an integer in \[1, 100000\]"):
        kinematic(games=games)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"guard": "lazy"}, "guard"),
        ({"backend": "gazebo"}, "backend"),
        ({"seed": -1}, "seed"),
        ({"first_epoch": -1}, "first_epoch"),
        ({"invader_start": (40.0, 5.0, 0.0)}, "invader_start"),
        ({"guard_start": (5.0, 6.0, 0.0)}, "guard_start"),
        ({"invader_start": (19.0, 15.0, 0.0)}, "invader_start"),
        ({"guard_start": (5.0, 25.0, 0.0, 1.0)}, "guard_start"),
        ({"qtable_init": "/nonexistent/table.npz"}, "qtable_init"),
    ],
)
def test_bad_fields_are_named(changes, field):
    with pytest.raises(ConfigError, match=field):
        kinematic(**changes)


def test_a_qtable_file_of_the_wrong_shape_is_refused(tmp_path):
    rb = default_rule_base()
    bad = tmp_path / "bad.npz"
    np.savez(
        bad,
        q=np.zeros((10, 8)),
        theta_centres=rb.theta_centres,
        d_centres=rb.d_centres,
        actions=rb.actions,
        meta=np.array(json.dumps({"schema_version": 1, "defuzz": "arithmetic"})),
    )
    with pytest.raises(ConfigError, match=r"qtable_init.*shape \(10, 8\)"):
        kinematic(qtable_init=str(bad))
    # A valid table over other partitions does not fit the session's rule base either.
    coarse = RuleBase(np.array([0.0, np.pi, 2 * np.pi]), rb.d_centres, rb.actions)
    other = tmp_path / "coarse.npz"
    save_qtable(other, QTable(np.zeros((coarse.n_rules, coarse.n_actions)), coarse))
    with pytest.raises(ConfigError, match=r"qtable_init.*needs \(225, 8\)"):
        kinematic(qtable_init=str(other))


def test_warm_start_records_the_file_and_starts_from_it(tmp_path, small):
    path = tmp_path / "sim.npz"
    save_qtable(path, QTable(small.q.copy()))
    cfg = kinematic(games=1, qtable_init=str(path))
    assert cfg.qtable_init == str(path.resolve())
    assert cfg.qtable_init_sha256 == file_sha256(path)
    warm = run_session(cfg, tmp_path / "warm")
    cold = run_session(kinematic(games=1), tmp_path / "cold")
    assert not np.array_equal(warm.q, cold.q)
    assert json.loads((tmp_path / "warm" / "summary.json").read_text())["qtable_init"] == str(
        path.resolve()
    )
    save_qtable(path, QTable(np.zeros_like(small.q)))  # the file changes under the config
    with pytest.raises(ConfigError, match="changed since its sha256"):
        run_session(cfg, tmp_path / "warm2")


def test_config_round_trip():
    cfg = kinematic(
        guard="irrational",
        first_epoch=400,
        decay=False,
        physics=PhysicsParams(patches=(WetPatch(10, 10, 12, 12),), start_heading_jitter=0.0),
    )
    assert SessionConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert cfg.factors(0) == cfg.factors(7) == cfg.fql.factors(400)
    with pytest.raises(ConfigError, match="unknown key"):
        SessionConfig.from_dict({**cfg.to_dict(), "gmaes": 3})


# -- the physics backend -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("estimator", "engine"), [("none", "pybullet"), ("kalman", "pybullet"), ("none", "mujoco")]
)
def test_physics_session_resumes_identically(tmp_path, estimator, engine):
    tracker = TrackerParams(position_noise=0.02, filter=estimator)
    physics = PhysicsParams.for_engine(engine, tracker=tracker)
    cfg = SessionConfig(backend="physics", games=2, seed=3, physics=physics)
    whole = run_session(cfg, tmp_path / "whole")
    with pytest.raises(Interrupt):
        run_session(cfg, tmp_path / "parts", progress=interrupt_after(1))
    parts = run_session(cfg, tmp_path / "parts", resume=True)
    assert parts.q.tobytes() == whole.q.tobytes()
    assert without_wall(tmp_path / "parts" / "games.csv") == without_wall(
        tmp_path / "whole" / "games.csv"
    )
    assert_all_files_load(tmp_path / "parts")


def test_a_directory_runs_one_session_at_a_time(tmp_path):
    out = tmp_path / "s"
    errors = []

    def progress(done, total, running):
        if done == 1:
            with pytest.raises(ConfigError, match="another process is running") as err:
                run_session(kinematic(games=2), out, resume=True)
            errors.append(err.value)

    run_session(kinematic(games=2), out, progress=progress)
    assert len(errors) == 1
    run_session(kinematic(games=2), out, resume=True)  # the lock went with the session


def test_evaluating_a_fixed_table_is_greedy_repeatable_and_leaves_it_alone(small):
    table = QTable(small.q.copy())
    a = evaluate_qtable(table, small.config, games=3)
    b = evaluate_qtable(table, small.config, games=3)
    assert a.shape == (3,) and np.array_equal(a, b)
    assert np.array_equal(table.q, small.q)
    assert len(set(a.tolist())) > 1  # the start jitter differs from game to game


@pytest.mark.slow
def test_a_warm_start_resumes_by_checksum_once_its_file_has_moved(tmp_path, small, monkeypatch):
    # Every learning window counts as worse: the table as given is put back after game 20,
    # from the checkpoint, since its file is gone by then.
    monkeypatch.setattr("learning.experiments.online.config.FINETUNE_MARGIN", -100.0)
    monkeypatch.setattr("learning.experiments.online.config.FINETUNE_SPREAD", -100.0)
    init = tmp_path / "init.npz"
    save_qtable(init, QTable(small.q.copy()))
    config = kinematic(games=22, qtable_init=str(init), schedule="finetune")
    whole = run_session(config, tmp_path / "whole")
    assert [row["phase"] for row in whole.log][19:] == ["learn", "frozen", "frozen"]
    out = tmp_path / "moved"
    with pytest.raises(Interrupt):
        run_session(config, out, progress=interrupt_after(12))
    init.rename(tmp_path / "elsewhere.npz")
    stored = SessionConfig.from_dict(json.loads((out / "session.json").read_text()))
    result = run_session(stored, out, resume=True)
    assert result.q.tobytes() == whole.q.tobytes()
    assert without_wall(out / "games.csv") == without_wall(tmp_path / "whole" / "games.csv")


# -- the actor-critic online -----------------------------------------------------------------


def actor_critic(**changes):
    return kinematic(**{**ONLINE_PRESETS["improved"], "games": 5, **changes})


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_an_actor_critic_session_learns_and_resumes_identically(tmp_path, backend):
    if backend == "physics":
        pytest.importorskip("pybullet")
    cfg = actor_critic(backend=backend, games=3 if backend == "physics" else 5)
    whole = run_session(cfg, tmp_path / "whole")
    assert whole.critic is not None and whole.critic.any()
    with pytest.raises(Interrupt):
        run_session(cfg, tmp_path / "parts", progress=interrupt_after(2))
    parts = run_session(cfg, tmp_path / "parts", resume=True)
    assert parts.q.tobytes() == whole.q.tobytes()
    assert parts.critic.tobytes() == whole.critic.tobytes()
    assert without_wall(tmp_path / "parts" / "games.csv") == without_wall(
        tmp_path / "whole" / "games.csv"
    )
    with open(tmp_path / "whole" / "games.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["sigma"]) for r in rows[:2]] == [0.6, 0.6 * 0.97] and "alpha" not in rows[0]
    table = load_qtable(tmp_path / "whole" / "qtable.npz")
    assert table.learner == "facl" and np.array_equal(table.critic, whole.critic)


def test_an_actor_critic_table_warm_starts_an_actor_critic_session_only(tmp_path, run_cli):
    first = run_session(actor_critic(), tmp_path / "first")
    path = tmp_path / "first" / "qtable.npz"
    warm = run_session(actor_critic(qtable_init=str(path), seed=12), tmp_path / "warm")
    # The first decision of the warm session acts on the stored actor, not a fresh one.
    assert not np.array_equal(warm.q, first.q) and warm.log[0]["payoff"] != first.log[0]["payoff"]
    with pytest.raises(ConfigError, match="made by the facl learner; the session's learner is fql"):
        kinematic(qtable_init=str(path))
    # The command line takes the learner from the table.
    args = ["online", "--guard", "optimal", "--backend", "kinematic", "--games", "2"]
    code, _, err = run_cli([*args, "--qtable-init", path, "--out", tmp_path / "c"])
    assert code == 0, err
    assert json.loads((tmp_path / "c" / "session.json").read_text())["learner"] == "facl"
    code, _, err = run_cli([*args, "--qtable-init", path, "--schedule", "finetune",
                            "--out", tmp_path / "d"])  # fmt: skip
    assert code == 2 and "--schedule: only for the paper (FQL) learner" in err
