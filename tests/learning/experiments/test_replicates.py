"""Replicate online sessions: each replicate is the single session of its seed, the aggregate
does not depend on the workers, a kill -9 resumes exactly and leaves no worker behind, bad input
and refusals; the fine-tuning schedule. Kinematic sessions of a few games."""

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
from session_files import without_wall

from learning.cli import main
from learning.experiments.online.config import (
    FINETUNE,
    FINETUNE_MARGIN,
    FINETUNE_PROBE,
    FINETUNE_WINDOW,
    SessionConfig,
    finetune_phase,
)
from learning.experiments.online.replicates import replicate_seeds, run_replicates, session_dir
from learning.experiments.online.session import run_session
from learning.qtable import QTable, save_qtable
from sim.util.stats import mean_interval
from sim.util.validate import ConfigError

ROOT = Path(__file__).resolve().parents[3]
CONFIG = SessionConfig(backend="kinematic", games=5, seed=3)


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """Three replicate sessions of five games on two worker processes."""
    out = tmp_path_factory.mktemp("replicates") / "agg"
    return run_replicates(CONFIG, 3, out, workers=2)


def test_each_replicate_is_the_single_session_of_its_seed(three, tmp_path):
    seeds = replicate_seeds(CONFIG.seed, 3)
    assert three.seeds == seeds and len(set(seeds)) == 3
    for r in (0, 2):
        alone = run_session(
            SessionConfig(backend="kinematic", games=5, seed=seeds[r]), tmp_path / f"{r}"
        )
        directory = session_dir(three.out, r)
        assert without_wall(directory / "games.csv") == without_wall(alone.out / "games.csv")
        assert np.array_equal(three.payoffs[r], alone.payoffs)


def test_the_aggregate_does_not_depend_on_the_workers(three, tmp_path):
    inline = run_replicates(CONFIG, 3, tmp_path / "inline", workers=1)
    assert [p.tolist() for p in inline.payoffs] == [p.tolist() for p in three.payoffs]
    drop = {"wall_s", "files", "sessions_dirs"}
    a = {k: v for k, v in inline.summary.items() if k not in drop}
    b = {k: v for k, v in three.summary.items() if k not in drop}
    assert a == b


def test_the_aggregate_level_is_over_sessions_with_its_interval(three):
    s = three.summary
    lasts = [float(np.mean(p[-20:])) for p in three.payoffs]
    assert s["level"]["n"] == 3
    assert s["level"]["mean"] == pytest.approx(np.mean(lasts))
    assert s["level"]["sd"] == pytest.approx(np.std(lasts, ddof=1))
    assert s["level"]["ci_low"] < s["level"]["mean"] < s["level"]["ci_high"]
    assert s["reached_of"] == 15 and len(s["reached_streaks_at_end"]) == 3
    rows = list(csv.DictReader(open(three.out / "sessions.csv")))
    assert [float(r["last_mean"]) for r in rows] == lasts
    assert json.loads((three.out / "summary.json").read_text())["level"] == s["level"]
    assert imread(three.out / "payoff_per_game.png").ndim == 3


def test_mean_interval_is_the_t_interval():
    s = mean_interval([1.0, 2.0, 3.0, 4.0])
    assert s["mean"] == 2.5 and s["sd"] == pytest.approx(1.2909944)
    # t(0.975, 3) = 3.182446: half width 3.182446 * 1.290994 / 2
    assert s["half_width"] == pytest.approx(2.054255, abs=1e-5)
    one = mean_interval([4.2])
    assert one["mean"] == 4.2 and one["half_width"] is None and one["sd"] is None


def test_refusals(three, tmp_path):
    with pytest.raises(ConfigError, match="already holds 3 replicate sessions"):
        run_replicates(CONFIG, 3, three.out)
    with pytest.raises(ConfigError, match="other settings"):
        run_replicates(CONFIG, 4, three.out, resume=True)
    with pytest.raises(ConfigError, match="nothing to resume"):
        run_replicates(CONFIG, 3, tmp_path / "none", resume=True)
    with pytest.raises(ConfigError, match="replicates: must be an integer in"):
        run_replicates(CONFIG, 0, tmp_path / "zero")
    single = run_session(CONFIG, tmp_path / "single")
    with pytest.raises(ConfigError, match="single online session"):
        run_replicates(CONFIG, 2, single.out)
    assert not (tmp_path / "zero").exists()


def _children(pid):
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        found.update(int(v) for v in text)
    return found


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_then_resume_gives_the_uninterrupted_aggregate(three, tmp_path):
    config = SessionConfig(backend="kinematic", games=40, seed=3)
    reference = run_replicates(config, 3, tmp_path / "reference", workers=2)
    out = tmp_path / "killed"
    code = (
        "from learning.experiments.online.config import SessionConfig\n"
        "from learning.experiments.online.replicates import run_replicates\n"
        f"run_replicates(SessionConfig.from_dict({config.to_dict()!r}), 3, {str(out)!r}, "
        "workers=2)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    workers = set()
    try:
        deadline = time.monotonic() + 120.0
        first = session_dir(out, 0) / "games.csv"
        while proc.poll() is None and time.monotonic() < deadline:
            workers |= _children(proc.pid)
            if first.is_file() and len(first.read_text().splitlines()) > 5:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the replicates ended before they could be killed"
        workers |= _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert workers
    deadline = time.monotonic() + 10.0
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "a worker outlived its parent"
    assert not (out / "summary.json").exists()
    resumed = run_replicates(config, 3, out, resume=True, workers=2)
    for r in range(3):
        assert without_wall(session_dir(out, r) / "games.csv") == without_wall(
            session_dir(reference.out, r) / "games.csv"
        )
    assert resumed.summary["level"] == reference.summary["level"]


# -- the command line and the fine-tuning schedule ------------------------------------------


@pytest.mark.slow
def test_online_replicates_on_the_command_line(run_cli, tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["online", "--guard", "irrational", "--backend", "kinematic", "--games", 3]
    code, stdout, _ = run_cli([*args, "--replicates", 2, "--out", out, "--json"])
    assert code == 0
    s = json.loads(stdout)
    assert s["replicates"] == 2 and s["level"]["n"] == 2 and s["schedule"] == "paper"
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["session-00", "session-01"]
    code, _, err = run_cli([*args, "--replicates", 2, "--out", out])
    assert code == 2 and "resume" in err


@pytest.mark.parametrize(
    "extra, phrase",
    [
        (["--replicates", "0"], "--replicates"),
        (["--schedule", "finetune"], "--schedule: finetune refines a trained table"),
        (["--schedule", "gentle"], "--schedule"),
        (["--workers", "2"], "--workers: only with --replicates"),
        (["--backend", "physics", "--robot-contact", "touch"], "--robot-contact"),
    ],
)
def test_online_bad_input(tmp_path, capsys, monkeypatch, extra, phrase):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["online", "--guard", "optimal", "--backend", "kinematic", *extra])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and phrase in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_finetune_phases():
    level = [4.0] * FINETUNE_PROBE
    assert finetune_phase([]) == finetune_phase(level[:-1]) == "probe"
    assert finetune_phase(level) == "learn"
    good = level + [4.0 + FINETUNE_MARGIN] * (FINETUNE_WINDOW + 5)
    assert finetune_phase(good) == "learn"
    bad = level + [4.0] * 3 + [4.2] * FINETUNE_WINDOW
    assert finetune_phase(bad[: FINETUNE_PROBE + 3 + 4]) == "learn"  # a window not yet full
    assert finetune_phase(bad) == "frozen"
    assert finetune_phase([*bad, 3.0, 3.0, 3.0]) == "frozen"  # for the rest of the session
    # Probe games that spread widen the margin: the same +0.2 is then within chance.
    spread = [3.7, 4.3] * (FINETUNE_PROBE // 2)
    assert finetune_phase(spread + [4.2] * FINETUNE_WINDOW) == "learn"
    assert finetune_phase(spread + [4.8] * FINETUNE_WINDOW) == "frozen"
    # A table that reaches the territory in most probe games has (next to) nothing to gain.
    assert finetune_phase([1.99] * FINETUNE_PROBE) == "frozen"
    assert finetune_phase([1.99] * 8 + [2.3] * 2) == "frozen"
    assert finetune_phase([1.99] * 7 + [2.3] * 3) == "learn"


@pytest.mark.slow
def test_finetune_session_probes_learns_and_falls_back_to_the_table(tmp_path, monkeypatch):
    table = tmp_path / "table.npz"
    trained = run_session(SessionConfig(backend="kinematic", games=30, seed=1), tmp_path / "t")
    save_qtable(table, QTable(trained.q))
    cfg = SessionConfig(
        backend="kinematic", games=35, seed=2, schedule="finetune", qtable_init=str(table)
    )
    s = run_session(cfg, tmp_path / "ft")
    phases = [row["phase"] for row in s.log]
    assert phases[:FINETUNE_PROBE] == ["probe"] * FINETUNE_PROBE
    assert all(row["alpha"] == 0.0 for row in s.log[:FINETUNE_PROBE])
    assert {row["epsilon"] for row in s.log} == {0.0}
    # Force the fall-back: any learning window counts as worse.
    monkeypatch.setattr("learning.experiments.online.config.FINETUNE_MARGIN", -100.0)
    monkeypatch.setattr("learning.experiments.online.config.FINETUNE_SPREAD", -100.0)
    s = run_session(cfg, tmp_path / "fallback")
    phases = [row["phase"] for row in s.log]
    first = FINETUNE_PROBE + FINETUNE_WINDOW
    assert phases[first:] == ["frozen"] * (35 - first) and phases[first - 1] == "learn"
    assert np.array_equal(s.q, trained.q)  # the table as given, not learned any further


def test_finetune_is_the_default_from_a_table_and_never_explores(run_cli, tmp_path, capsys, three):
    table = tmp_path / "table.npz"
    save_qtable(table, QTable(np.ones((225, 8))))
    with pytest.raises(ConfigError, match="finetune"):
        SessionConfig(schedule="finetune")
    cfg = SessionConfig(backend="kinematic", schedule="finetune", qtable_init=str(table))
    for k in (0, 50, 99):
        f = cfg.factors(k)
        assert (f.alpha, f.gamma, f.epsilon) == FINETUNE.at(k)
        assert f.epsilon == 0.0 and f.gamma == 0.0 and 0.0 < f.alpha <= 0.05
    args = ["online", "--guard", "optimal", "--backend", "kinematic", "--games", 2, "--json"]
    code, stdout, _ = run_cli([*args, "--qtable-init", table, "--out", tmp_path / "ft"])
    assert code == 0 and json.loads(stdout)["schedule"] == "finetune"
    code, stdout, _ = run_cli(
        [*args, "--qtable-init", table, "--schedule", "paper", "--out", tmp_path / "p"]
    )
    assert code == 0 and json.loads(stdout)["schedule"] == "paper"
