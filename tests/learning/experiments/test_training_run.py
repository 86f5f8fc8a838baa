"""Training as an experiment: every executor gives the same bits, and a killed run resumes."""

import csv
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from learning.experiments.online.config import SessionConfig
from learning.experiments.online.replicates import run_replicates
from learning.experiments.runs.train import (
    SIMULATION,
    load_simulations,
    store_simulation,
    train,
)
from learning.experiments.runs.train_outputs import start_training_dir
from learning.presets import preset
from learning.train.run import run_training
from sim.util.validate import ConfigError

ROOT = Path(__file__).resolve().parents[3]
KINEMATIC = preset("paper", guard="optimal", runs=3, epochs=6, seed=4)
PHYSICS = preset("paper", guard="optimal", runs=2, epochs=2, seed=4, backend="physics")


def tables(out: Path, runs: int) -> list[np.ndarray]:
    return [np.load(out / f"run-{i:02d}" / "qtable.npz")["q"] for i in range(runs)]


def same_training(a: Path, b: Path, runs: int) -> bool:
    pairs = zip(tables(a, runs), tables(b, runs), strict=True)
    curves = [(d / "test_payoffs.csv").read_bytes() for d in (a, b)]
    return all(np.array_equal(x, y) for x, y in pairs) and curves[0] == curves[1]


def test_train_equals_the_library_run_and_stores_every_simulation(tmp_path):
    result, summary = train(KINEMATIC, tmp_path / "t", workers=2)
    direct = run_training(KINEMATIC, workers=1)
    for got, want in zip(result.simulations, direct.simulations, strict=True):
        assert np.array_equal(got.q, want.q) and np.array_equal(got.test_payoffs, want.test_payoffs)
    assert not list((tmp_path / "t").glob(f"run-*/{SIMULATION}"))  # finished: state removed
    out = tmp_path / "stored"
    out.mkdir()
    for sim in direct.simulations:
        store_simulation(out, sim)
    stored = load_simulations(out, KINEMATIC)
    assert sorted(stored) == [0, 1, 2]
    for i, sim in stored.items():
        want = direct.simulations[i]
        assert np.array_equal(sim.q, want.q) and sim.steps == want.steps
        assert np.array_equal(sim.final_test.trajectory, want.final_test.trajectory, equal_nan=True)
        assert sim.final_test.outcome == want.final_test.outcome
    assert summary["mean"] == pytest.approx(direct.summary()["mean"], abs=0)


def start_training_dir_for(out: Path) -> None:
    out.mkdir()
    start_training_dir(out, KINEMATIC, resume=False)


def test_resume_runs_only_the_missing_simulations_and_gives_the_same_files(tmp_path):
    whole, _ = train(KINEMATIC, tmp_path / "whole", workers=2)
    part = tmp_path / "part"
    start_training_dir_for(part)
    for i in (0, 2):  # what a run killed after simulations 0 and 2 leaves
        store_simulation(part, whole.simulations[i])
    _, summary = train(KINEMATIC, part, workers=1, resume=True)
    assert summary["resumed_runs"] == [0, 2]
    assert same_training(tmp_path / "whole", part, KINEMATIC.runs)


def test_resume_refusals(tmp_path):
    with pytest.raises(ConfigError, match="nothing to resume"):
        train(KINEMATIC, tmp_path / "none", resume=True)
    train(KINEMATIC, tmp_path / "t", workers=1)
    other = preset("paper", guard="optimal", runs=3, epochs=6, seed=5)
    with pytest.raises(ConfigError, match=r"different training run \(seed: 4 -> 5\)"):
        train(other, tmp_path / "t", resume=True)


@pytest.mark.physics
@pytest.mark.slow
def test_physics_training_killed_then_resumed_equals_the_uninterrupted_run(tmp_path):
    whole = tmp_path / "whole"
    train(PHYSICS, whole, workers=2)
    killed = tmp_path / "killed"
    args = ["train", "--guard", "optimal", "--backend", "physics", "--runs", "2"]
    args += ["--epochs", "2", "--seed", "4", "--workers", "1", "--out", str(killed)]
    proc = subprocess.Popen([sys.executable, "-m", "learning.cli", *args], cwd=ROOT)
    try:
        deadline = time.monotonic() + 120.0
        while not (killed / "run-00" / SIMULATION).is_file() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert not (killed / "summary.json").exists()
    code = subprocess.run(
        [sys.executable, "-m", "learning.cli", *args, "--resume", "--json"], cwd=ROOT
    ).returncode
    assert code == 0
    assert same_training(whole, killed, PHYSICS.runs)


@pytest.mark.physics
@pytest.mark.slow
@pytest.mark.ray
def test_physics_training_on_ray_equals_the_process_pool(tmp_path, local_ray):
    train(PHYSICS, tmp_path / "process", workers=2)
    _, summary = train(PHYSICS, tmp_path / "ray", executor="ray", workers=2)
    assert summary["executor"] == "ray"
    assert same_training(tmp_path / "process", tmp_path / "ray", PHYSICS.runs)


def games_without_clock(path: Path) -> list[dict]:
    rows = list(csv.DictReader(open(path)))
    return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in rows]


@pytest.mark.slow
@pytest.mark.ray
def test_replicate_sessions_on_ray_equal_the_process_pool(tmp_path, local_ray):
    config = SessionConfig(guard="optimal", backend="kinematic", games=3, seed=4)
    a = run_replicates(config, 3, tmp_path / "process", workers=2)
    b = run_replicates(config, 3, tmp_path / "ray", workers=2, executor="ray")
    for i in range(3):
        session = f"session-{i:02d}"
        assert games_without_clock(a.out / session / "games.csv") == games_without_clock(
            b.out / session / "games.csv"
        )
        qa = np.load(a.out / session / "qtable.npz")["q"]
        assert np.array_equal(qa, np.load(b.out / session / "qtable.npz")["q"])
