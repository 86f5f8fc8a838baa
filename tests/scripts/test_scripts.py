"""Every script runs end to end at a tiny budget."""

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from learning.train.config import TrainingConfig
from learning.train.run import run_training

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def load(name):
    """The script ``scripts/NAME.py`` (``bench/kinematic``) as the module it is."""
    return importlib.import_module("scripts." + name.replace("/", "."))


def test_bench_kinematic():
    f = load("bench/kinematic").run(seconds=0.05)
    assert f["compiled_steps_per_s"] > f["plain_python_steps_per_s"] > 0


def test_bench_league():
    # A league of 6 x 6 on 4 starts: the same payoffs on one thread and two, and the plain
    # loop's games agree with the league's (both asserted inside run()).
    f = load("bench/league").run(workers=2, sample=4, epochs=2, starts=4)
    assert f["games"] == 6 * 6 * 4 and f["league_s"] > 0.0 and f["ratio"] > 1.0


def test_bench_fql():
    f = load("bench/fql").run(epochs=1, seconds=0.05, study=False)
    assert f["ratio"] > 1.0


@pytest.mark.parametrize("learning", [False, True])
def test_bench_physics(learning):
    # run() raises if the bare replay does not repeat the game: the ratio compares one world.
    f = load("bench/physics").run(games=1, learning=learning)
    assert f["learning"] is learning
    assert f["rtf"] > 1.0 and f["bare_rtf"] > f["rtf"] * 0.5
    assert f["breakdown_us"]["physics (stepSimulation)"] > 0.0
    assert f["steps"] == round(f["game_time_s"] / 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "improved"])
def test_sim_to_real(tmp_path, name):
    summary = load("measure/sim_to_real").run(
        games=1, out=tmp_path, runs=2, epochs=3, preset_name=name
    )
    setups = summary["guards"]["optimal"]
    assert list(setups) == [
        "kinematic", "kinematic-jitter", "physics", "physics-uncalibrated", "physics-touch",
        "physics-mujoco",
    ]  # fmt: skip
    assert len(setups["physics"]["gaps"]) == 2 and (tmp_path / "gaps.png").is_file()
    assert (
        setups["physics"]["gap_to"] == "kinematic-jitter" and "gap_exact_start" in setups["physics"]
    )
    # A header, then per guard and setup two tables and the NE invader.
    assert len((tmp_path / "tables.csv").read_text().splitlines()) == 1 + 2 * 6 * 3


@pytest.mark.parametrize("guard", ["optimal", "irrational"])
def test_the_simple_baseline_loop_plays_the_same_game(guard):
    import numpy as np

    from learning.fuzzy import default_rule_base
    from sim.core.config import GameConfig
    from sim.core.policies import GUARDS

    bench = load("bench/simple_loop")
    ours = run_training(TrainingConfig(guard=guard, runs=3, epochs=40, seed=3))
    p, rb = GameConfig().kernel(), default_rule_base()
    test = np.array([5.0, 5.0, 5.0, 25.0])
    # The baseline's greedy game with each of our trained tables is our final test game,
    # to the last bit: the same rules, fuzzy inference and steering.
    for sim in ours.simulations:
        args = (rb.theta_centres, rb.d_centres, rb.actions, 0.0, 0.0, 0.0)
        rng = np.random.default_rng(0)  # drawn, never decisive: epsilon is 0
        payoff, steps = bench._game(p, GUARDS[guard], test, sim.q.copy(), *args, rng)
        assert (payoff, steps) == (sim.test_payoffs[-1], sim.final_test.steps)
    mean, steps = bench.simple_study(guard, 2, 5, 0)
    assert math.isfinite(mean) and steps > 0


def test_the_simple_baseline_loop_runs_as_its_own_process():
    # A fresh process, as a user runs it: the project's helpers that the loop calls must be
    # registered with numba before the loop compiles (in this test session they already are).
    import subprocess

    argv = [
        sys.executable,
        str(SCRIPTS / "bench" / "simple_loop.py"),
        "--runs",
        "1",
        "--epochs",
        "2",
    ]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ratio territory / simple" in done.stdout


ALL_SCRIPTS = sorted(
    p.relative_to(SCRIPTS).with_suffix("").as_posix()
    for p in SCRIPTS.rglob("*.py")
    if p.name != "__init__.py"
)


@pytest.mark.parametrize("name", ALL_SCRIPTS)
def test_help_describes_every_option_and_runs_nothing(name, monkeypatch, capsys):
    module = load(name)
    parser = module.build_parser()
    for action in parser._actions:
        assert action.help and action.help.strip(), f"{name}: {action.option_strings} has no help"
    ran = []
    monkeypatch.setattr(module, "run", lambda *a, **k: ran.append(a), raising=False)
    with pytest.raises(SystemExit) as exit:
        module.main(["--help"])
    assert exit.value.code == 0 and not ran
    text = capsys.readouterr().out
    assert text.startswith("usage:") and parser.description in " ".join(text.split())
    assert parser.description.rstrip().endswith((".", ")")), parser.description  # not cut short


def test_a_misspelled_script_option_suggests_the_closest(capsys):
    with pytest.raises(SystemExit) as exit:
        load("bench/vector").main(["--secons", "2"])
    assert exit.value.code == 2
    assert "did you mean --seconds?" in capsys.readouterr().err


def test_bench_team_physics():
    f = load("bench/team_physics").run(rounds=1, time_limit=0.5)
    for label in ("1v1", "2v2", "3v3"):
        r = f[label]
        assert r["steps"] == 50 and r["rtf"] > 1.0 and r["bare_rtf"] > r["rtf"] * 0.5
        assert r["ratio"] > 1.0  # the players, tracker and rules cost something beside physics
        assert r["bare_us_per_robot_step"] > 0.0
    assert f["2v2"]["vs_1v1"] == pytest.approx(f["2v2"]["rtf"] / f["1v1"]["rtf"])


def test_bench_team():
    f = load("bench/team").run(seconds=0.05, games=3, seed=1)
    s = f["speed"]
    assert s["1v1_steps_per_s"] > 0 and s["2v2_steps_per_s"] > 0
    assert s["ratio_per_invader"] == pytest.approx(2 * s["ratio_per_step"])
    shapes = ["2v1", "1v2", "2v2", "3v2", "2v3", "3v3"]
    assert [f"{n}v{m}" for n, m in f["default_starts"]] == shapes
    assert [f"{n}v{m}" for n, m in f["random_starts"]] == shapes
    # 2v1 from the default starts: I_0 plays the paper's 1v1 against G_0 (NE 3.976), I_1 reaches.
    value, reached, n = f["default_starts"][2, 1]["ne", "optimal"]
    assert (reached, n) == (1, 2) and 2.9 < value < 3.0
    cell = f["random_starts"][2, 2]
    assert cell["optimal"]["n"] == cell["irrational"]["n"] == 3 and cell["invaders"] == 6
    assert 0 <= cell["reached_optimal"] <= 6


def test_team_learning():
    f = load("measure/team_learning").run(seeds=(100, 101), epochs=1, workers=1)
    assert set(f) == {"2v2", "3v2"}
    for shape in f.values():
        assert shape["ne_payoff"] > 0.0 and len(shape["rows"]) == 2
        for row in shape["rows"].values():
            assert row["payoff"]["n"] == 2 and row["payoff"]["half_width"] is not None


def test_team_sim_to_real_plays_a_model_table_on_the_robots():
    script = load("measure/team_sim_to_real")
    row = script.one_table("improved", 100, 1, 2)
    assert len(row["games"]) == 2 and row["robots"] == pytest.approx(np.mean(row["games"]))
    assert row["games"][0] != row["games"][1]  # each game its own start jitter and noise
    assert script.one_table("improved", 100, 1, 2) == row  # the seed fixes every draw
    ne = script.ne_team(1, 100)
    assert ne["model"] == pytest.approx(3.865, abs=5e-4) and len(ne["robots"]) == 1


def test_bench_vector():
    bench = load("bench/vector")
    f = bench.run(envs=(1, 8), seconds=0.05, rounds=1, threads=1, physics=False, floor_reps=1000)
    assert [r["envs"] for r in f["rows"]] == [1, 8]
    assert all(r["agent_steps_per_s"] == 4 * r["env_steps_per_s"] > 0 for r in f["rows"])
    assert f["batch_vs_single"] > 0 and "ratio" in bench.table(f)
    assert f["batch_2v2_ns_per_env_step_one_core"] > 0
    assert min(f["arithmetic_ns_per_env_step"].values()) > 0 and "chained" in bench.table(f)
