"""Studies: the study file and its bad input, a tiny study end to end, identical
tables on the process pool, inline and on Ray, resume after a kill, game checks that fail
their cell. Kinematic games except a few physics games of a few seconds."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from learning.cli import main
from learning.experiments.judge.evaluate import evaluate_table
from learning.experiments.online.config import SessionConfig
from learning.experiments.online.session import run_session
from learning.experiments.study import outputs as so
from learning.experiments.study.cells import CheckedBackend, GameCheckError, check_record
from learning.experiments.study.run import run_study
from learning.experiments.study.spec import CONFIG_KEYS, load_study, parse_study, physics_params
from learning.qtable import QTable, load_qtable, save_qtable
from sim.core.backend import KinematicBackend, Observation
from sim.core.config import GameConfig
from sim.core.policies import GameState, Pose
from sim.core.record import GameRecord
from sim.util.validate import ConfigError

ROOT = Path(__file__).resolve().parents[3]

TINY = (Path(__file__).parent / "tiny_study.toml").read_text()
"""8 kinematic cells: 2 guards x (frozen, online) x 2 replicates, about a second each."""

PHYSICS = """\
name = "wet"
seed = 1
train = { epochs = 20 }

[base]
backend = "physics"
time_limit = 4
patch_x_min = 5
patch_y_min = 3
patch_x_max = 12
patch_y_max = 10

[measure]
frozen = { games = 3 }
online = { games = 4 }

[[sweep]]
name = "drop"
set = { floor_friction = 1.0, drop_game = 3, drop_friction = 0.3 }

[[sweep]]
name = "patch"
axes = { patch_friction = [0.1, 0.6] }
"""
"""6 physics cells of 4 s games: a traction drop at game 3, a wet patch's friction."""


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny study run once through the command line on 2 worker processes."""
    root = tmp_path_factory.mktemp("tiny")
    path = write(root, TINY)
    out = root / "out"
    code = main(["study", str(path), "--out", str(out), "--workers", "2", "--json"])
    assert code == 0
    return path, out


# -- the study file ---------------------------------------------------------------------------


def test_cells_are_the_product_of_axes_measures_and_replicates(tmp_path):
    spec = load_study(write(tmp_path, TINY))
    assert spec.name == "tiny" and len(spec.cells) == 8
    keys = [(c.params["guard"], c.measure, c.replicate) for c in spec.cells]
    assert keys == [
        (g, m, r) for g in ("optimal", "irrational") for m in ("frozen", "online") for r in (0, 1)
    ]
    assert [c.index for c in spec.cells] == list(range(8))
    assert all(c.options["games"] == (3 if c.measure == "frozen" else 6) for c in spec.cells)
    # Independent seeds, spawned from one SeedSequence: all distinct, the same on every read.
    seeds = [s for c in spec.cells for s in (c.seed, c.drop_seed)]
    assert len(set(seeds)) == 16 and all(0 <= s < 2**63 for s in seeds)
    assert [c.seed for c in load_study(write(tmp_path, TINY, "again.toml")).cells] == seeds[::2]
    other = load_study(write(tmp_path, TINY.replace("seed = 4", "seed = 5"), "other.toml"))
    assert not {c.seed for c in other.cells} & set(seeds)
    # Kinematic cells blank the physics-only keys; the jitter applies to both backends.
    params = spec.cells[0].params
    assert list(params) == list(CONFIG_KEYS)
    assert params["floor_friction"] is None and params["start_position_jitter"] == 0.02


def test_physics_keys_become_physics_params(tmp_path):
    spec = load_study(write(tmp_path, PHYSICS))
    assert [c.sweep for c in spec.cells] == ["drop"] * 2 + ["patch"] * 4
    drop = spec.cells[0].params
    assert (drop["floor_friction"], drop["drop_game"], drop["drop_friction"]) == (1.0, 3, 0.3)
    p = physics_params(spec.cells[2].params)
    assert p.patches[0].friction == 0.1 and p.patches[0].x_max == 12
    assert p.tracker.latency == 1 and p.floor_friction == 0.8  # the lab defaults
    assert physics_params(drop, floor_friction=0.3).floor_friction == 0.3
    # A patch whose friction is not given has the WetPatch default.
    assert physics_params(spec.cells[0].params).patches[0].friction == 0.2
    # The referee's centre-distance rule by default; the touch rule is an axis like any other.
    assert p.robot_contact == "pass"
    both = 'patch_friction = [0.1, 0.6], robot_contact = ["pass", "capture"]'
    rules = load_study(
        write(tmp_path, PHYSICS.replace("patch_friction = [0.1, 0.6]", both), "rules.toml")
    )
    assert [physics_params(c.params).robot_contact for c in rules.cells[2:]] == [
        "pass",
        "pass",
        "capture",
        "capture",
    ] * 2


def merged(base, changes):
    """``base`` with ``changes`` merged in, table by table."""
    out = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out


BAD = [
    ({"flavour": 1}, "unknown key flavour"),
    ({"base": {"flor_friction": 0.5}}, "base.flor_friction (did you mean base.floor_friction?)"),
    ({"axes": {"guard": []}}, "axes.guard: the axis has no values"),
    ({"axes": {"guard": "optimal"}}, "axes.guard: must be a list"),
    (
        {"base": {"backend": "physics"}, "axes": {"floor_friction": [0.5, 11.0]}},
        "axes.floor_friction: must lie in [0, 10], got 11.0",
    ),
    ({"axes": {"guard": ["optimal", "optimal"]}}, "a value is listed twice"),
    (
        {"base": {"backend": "physics"}, "axes": {"latency_ms": [0, 15]}},
        "latency_ms: must be a whole number of 10 ms",
    ),
    ({"base": {"latency_ms": 2000}}, "base.latency_ms: must lie in [0, 1000]"),
    ({"base": {"position_noise": -0.1}}, "position_noise: must lie in [0, 1]"),
    ({"base": {"wheel_separation": 0}}, "wheel_separation: must lie in (0, 10]"),
    ({"axes": {"guard": ["sleepy"]}}, "guard: must be one of optimal, irrational"),
    ({"axes": {"robot_contact": ["touch"]}}, "robot_contact: must be one of pass, capture"),
    ({"measure": {"online": {"schedule": "finetune"}}}, "set warm_start = true"),
    ({"measure": {"online": {"schedule": "slow"}}}, "schedule: must be one of paper, finetune"),
    (
        {"base": {"backend": "kinematic", "robot_contact": "capture"}},
        "robot_contact only apply to the physics backend",
    ),
    ({"base": {"substeps": 2.5}}, "substeps: must be an integer in [1, 100]"),
    ({"base": {"floor_friction": True}}, "must be a number, got True"),
    ({"base": {"time_limit": float("nan")}}, "time_limit: must be a number, got nan"),
    ({"base": {"time_limit": 0.001}}, "dt: must be <= time_limit=0.001"),
    (
        {
            "axes": {
                "floor_friction": [k / 200 for k in range(1000)],
                "position_noise": [k / 2000 for k in range(1000)],
                "start_position_jitter": [k / 2000 for k in range(1000)],
            }
        },
        "cells or more; at most 100000",
    ),
    ({"axes": {"bogus": [1]}}, "unknown key axes.bogus"),
    (
        {"base": {"backend": "physics", "drop_game": 7, "drop_friction": 0.3}},
        "drop_game = 7 must lie in [2, 3]",
    ),
    ({"base": {"backend": "physics", "drop_game": 3}}, "drop_game = 3 needs drop_friction"),
    ({"base": {"backend": "physics", "drop_friction": 0.3}}, "drop_friction needs drop_game"),
    ({"base": {"backend": "physics", "patch_friction": 0.1}}, "a wet patch needs patch_x_min"),
    (
        {
            "base": {
                "backend": "physics",
                "patch_x_min": 20,
                "patch_x_max": 10,
                "patch_y_min": 1,
                "patch_y_max": 2,
            }
        },
        "x_min < x_max",
    ),
    (
        {"base": {"backend": "kinematic", "floor_friction": 0.5}},
        "floor_friction only apply to the physics backend",
    ),
    ({"measure": {"frozen": {"games": 0}}}, "measure.frozen.games: must be an integer in [1,"),
    ({"measure": {"frozen": {"game": 3}}}, "measure.frozen.game (did you mean"),
    ({"measure": {"online": {"summary_last": 9}}}, "online.summary_last: must be an integer"),
    ({"measure": {"live": {"games": 3}}}, "unknown key measure.live"),
    ({"measure": {"online": {"warm_start": "yes"}}}, "warm_start: must be true or false"),
    ({"checks": {"max_tilt_deg": 120}}, "checks.max_tilt_deg: must lie in (0, 90]"),
    ({"checks": {"tilt": 1}}, "unknown key checks.tilt"),
    ({"replicates": 0}, "replicates: must be an integer in [1, 1000], got 0"),
    ({"seed": -1}, "seed: must be an integer >= 0"),
    ({"qtable": "missing.npz"}, "give either qtable"),
    ({"train": {"preset": "best"}}, "train.preset: must be one of"),
    ({"train": {"epochs": 0}}, "train.epochs: must be an integer"),
    ({"train": {"guard": "lazy"}}, "train.guard: must be one of"),
    ({"sweep": [{"name": "a"}]}, "give either [axes]"),
    ({"name": "a/b"}, "name: must be a non-empty string without '/'"),
]


@pytest.mark.parametrize("changes, phrase", BAD)
def test_bad_studies_are_refused_naming_the_key(changes, phrase):
    from learning.experiments.study.spec import (
        tomllib,  # the standard library's, or tomli on Python 3.10
    )

    data = merged(tomllib.loads(TINY), changes)
    with pytest.raises(ConfigError) as err:
        parse_study(data, source="bad.toml")
    message = str(err.value)
    assert phrase in message, message
    assert message.startswith("bad.toml: ") and "\n" not in message


def test_more_bad_study_files(tmp_path):
    def refused(text, phrase):
        with pytest.raises(ConfigError) as err:
            load_study(write(tmp_path, text))
        assert phrase in str(err.value), str(err.value)

    refused("name = \n", "not valid TOML")
    refused("[measure]\nfrozen = { games = 3 }\n", "needs a sim-trained table")
    refused("train = { epochs = 5 }\n[axes]\nguard = ['optimal']\n", "no measure")
    refused(
        "[base]\nbackend = 'kinematic'\n[measure]\nonline = { games = 2 }\n"
        "[axes]\nfloor_friction = [0.5]\n",
        "floor_friction only apply to the physics backend",
    )
    refused(
        "[measure]\nonline = { games = 2 }\n[[sweep]]\nname = 'a'\n[[sweep]]\nname = 'a'\n",
        "used twice",
    )
    refused("qtable = 'nothing.npz'\n[measure]\nfrozen = { games = 2 }\n", "nothing.npz: no such")
    with pytest.raises(ConfigError, match="no such study file"):
        load_study(tmp_path / "absent.toml")


def test_a_given_qtable_is_read_relative_to_the_study_file(tmp_path):
    save_qtable(tmp_path / "t.npz", QTable.zeros())
    spec = load_study(
        write(
            tmp_path,
            'qtable = "t.npz"\n[base]\nbackend = "kinematic"\n[measure]\nfrozen = { games = 2 }\n',
        )
    )
    assert spec.qtable_path == str(tmp_path / "t.npz") and spec.normal["qtable"]["sha256"]


# -- end to end -------------------------------------------------------------------------------


def test_tiny_study_end_to_end(tiny, capsys):
    path, out = tiny
    table = rows(out / "results.csv")
    assert list(table[0]) == list(so.TABLE_COLUMNS)
    assert len(table) == 4 * 3 + 4 * 6  # one row per game
    assert [(r["cell"], r["game"]) for r in table] == [
        (str(c), str(g)) for c in range(8) for g in range(1, (3 if c % 4 < 2 else 6) + 1)
    ]
    assert {r["outcome"] for r in table} <= {"captured", "reached", "timeout"}
    assert all(math.isfinite(float(r["payoff"])) and float(r["duration_s"]) > 0 for r in table)
    spec = load_study(path)
    assert {int(r["seed"]) for r in table} == {c.seed for c in spec.cells}
    cells = rows(out / "cells.csv")
    assert len(cells) == 8 and list(cells[0]) == list(so.CELL_SUMMARY_COLUMNS)
    for cell in cells:
        games = [float(r["payoff"]) for r in table if r["cell"] == cell["cell"]]
        assert float(cell["mean"]) == pytest.approx(np.mean(games))
        assert float(cell["ci_low"]) <= float(cell["mean"]) <= float(cell["ci_high"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["finished"] == 8 and summary["games"] == 36
    assert len(summary["groups"]) == 4 and summary["failures"] == []
    assert imread(out / "payoff_vs_main_guard.png").ndim == 3
    assert load_qtable(out / "qtables" / "optimal.npz").meta["train"]["epochs"] == 20
    assert sorted(p.name for p in (out / "cells").iterdir()) == [f"c{i:05d}.json" for i in range(8)]
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    parquet = pq.read_table(out / "results.parquet").to_pylist()
    assert len(parquet) == len(table) and parquet[5]["payoff"] == float(table[5]["payoff"])


def test_cells_are_the_sessions_and_evaluations_they_claim(tiny):
    """A cell without a drop is `territory online --seed S` / `evaluate --seed S` on its setup."""
    path, out = tiny
    spec = load_study(path)
    table = rows(out / "results.csv")
    online = spec.cells[2]
    assert online.measure == "online"
    config = SessionConfig(
        guard="optimal",
        backend="kinematic",
        games=6,
        seed=online.seed,
        physics=physics_params(online.params),
    )
    session = run_session(config, out.parent / "by-hand")
    assert [float(r["payoff"]) for r in table if r["cell"] == "2"] == list(session.payoffs)
    frozen = spec.cells[4]
    assert frozen.measure == "frozen" and frozen.params["guard"] == "irrational"
    from learning.experiments.online.session import session_backend

    evaluation = evaluate_table(
        load_qtable(out / "qtables" / "irrational.npz"),
        "irrational",
        games=3,
        seed=frozen.seed,
        world=lambda rng: session_backend(config, rng),
    )
    assert [float(r["payoff"]) for r in table if r["cell"] == "4"] == list(evaluation.payoffs)


@pytest.mark.slow
@pytest.mark.ray
def test_identical_tables_on_a_local_ray(tiny, tmp_path, local_ray):
    path, out = tiny
    code = main(
        [
            "study",
            str(path),
            "--executor",
            "ray",
            "--workers",
            "2",
            "--out",
            str(tmp_path / "ray"),
            "--json",
        ]
    )
    assert code == 0
    for name in ("results.csv", "cells.csv"):
        assert (tmp_path / "ray" / name).read_bytes() == (out / name).read_bytes()


@pytest.fixture(scope="module")
def wet(tmp_path_factory):
    """The physics study run once, in this process."""
    root = tmp_path_factory.mktemp("wet")
    spec = load_study(write(root, PHYSICS))
    return spec, run_study(spec, root / "out", executor="inline")


def test_physics_study_with_a_traction_drop_and_a_wet_patch(wet):
    _, result = wet
    out = result.out
    assert result.complete and not result.failures
    table = rows(out / "results.csv")
    for cell in ("0", "1"):  # frozen and online, the floor turns to 0.3 from game 3 on
        games = [r for r in table if r["cell"] == cell]
        assert [r["game_floor_friction"] for r in games] == ["1.0", "1.0", "0.3"] + ["0.3"] * (
            len(games) - 3
        )
        # Two evaluations or two chained sessions: their own seeds before and after the drop.
        assert len({r["seed"] for r in games[:2]}) == 1 and games[2]["seed"] != games[0]["seed"]
    assert {r["patch_friction"] for r in table if r["sweep"] == "patch"} == {"0.1", "0.6"}
    names = {Path(p).name for p in result.summary["files"]["figures"]}
    assert names == {"recovery_drop.png", "payoff_vs_patch_patch_friction.png"}
    drop = [c for c in result.summary["cell_summaries"] if c["sweep"] == "drop"]
    assert all(c["before_drop_mean"] is not None for c in drop)


def test_a_chained_session_continues_the_first_table_and_schedule(wet, tmp_path):
    """The second session of a drop starts from the first's table at epoch G - 1."""
    spec, result = wet
    cell = spec.cells[1]
    assert cell.measure == "online" and cell.params["drop_game"] == 3
    table = [r for r in result.rows if r["cell"] == 1]
    p, game = cell.params, GameConfig(time_limit=4.0)
    first = run_session(
        SessionConfig(games=2, seed=cell.seed, physics=physics_params(p), game=game),
        tmp_path / "a",
    )
    second = run_session(
        SessionConfig(
            games=2,
            seed=cell.drop_seed,
            physics=physics_params(p, floor_friction=0.3),
            game=game,
            qtable_init=str(tmp_path / "a" / "qtable.npz"),
            first_epoch=2,
        ),
        tmp_path / "b",
    )
    assert [r["payoff"] for r in table] == [*first.payoffs, *second.payoffs]
    assert [row["epoch"] for row in second.log] == [2, 3]


# -- the output directory ---------------------------------------------------------------------


def test_the_output_directory_is_checked_before_anything_runs(run_cli, tiny, tmp_path, capsys):
    path, out = tiny
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    other = write(tmp_path, TINY.replace("seed = 4", "seed = 9"), "other.toml")
    code, _, err = run_cli(["study", other, "--out", out, "--resume"])
    assert code == 2 and "holds a different study" in err and "seed: 4 -> 9" in err
    assert err.count("\n") == 1
    code, _, err = run_cli(["study", path, "--out", out])
    assert code == 2 and "already holds this study (8 of 8 cells finished)" in err
    assert "--resume" in err and err.count("\n") == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before
    code, _, err = run_cli(["study", path, "--out", tmp_path / "none", "--resume"])
    assert code == 2 and "holds no study to resume" in err and not (tmp_path / "none").exists()
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "mine.txt").write_text("x")
    code, _, err = run_cli(["study", path, "--out", tmp_path / "notes"])
    assert code == 2 and "not empty and holds no study" in err
    assert [p.name for p in (tmp_path / "notes").iterdir()] == ["mine.txt"]


@pytest.mark.parametrize(
    "extra, phrase",
    [
        (["--address", "localhost:6379"], "--address: only with --executor ray"),
        (["--workers", "0"], "--workers"),
        (["--executor", "dask"], "--executor"),
    ],
)
def test_study_command_bad_input(run_cli, tmp_path, capsys, extra, phrase):
    path = write(tmp_path, TINY)
    out = tmp_path / "o"
    try:
        code, _, err = run_cli(["study", path, "--out", out, *extra])
    except SystemExit as exc:  # argparse's own errors
        code, err = exc.code, capsys.readouterr().err
    assert code == 2 and phrase in err and err.count("\n") == 1
    assert not out.exists()


def test_bad_study_file_on_the_command_line(run_cli, tmp_path, capsys):
    path = write(tmp_path, TINY.replace("[axes]", "[axes]\nfloor_frict = [1.0]"))
    code, _, err = run_cli(["study", path, "--out", tmp_path / "o"])
    assert code == 2 and "unknown key axes.floor_frict" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_missing_ray_names_the_extra(run_cli, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    code, _, err = run_cli(
        ["study", write(tmp_path, TINY), "--executor", "ray", "--out", tmp_path / "o"]
    )
    assert code == 2 and "pip install .[cluster]" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


# -- resume -----------------------------------------------------------------------------------


@pytest.mark.slow
def test_resume_redoes_only_the_missing_cells(tiny, tmp_path):
    path, out = tiny
    spec = load_study(path)
    copy = tmp_path / "copy"
    run_study(spec, copy, executor="inline")
    for index in (1, 6):
        so.cell_path(copy, index).unlink()
    result = run_study(spec, copy, executor="inline", resume=True)
    assert sorted(result.ran) == [1, 6] and result.reused == [0, 2, 3, 4, 5, 7]
    # In this process or on the pool's workers: the very same tables.
    for name in ("results.csv", "cells.csv"):
        assert (copy / name).read_bytes() == (out / name).read_bytes()
    again = run_study(spec, copy, executor="inline", resume=True)
    assert again.ran == [] and again.complete
    # An edited payoff in a cell file no longer matches its checksum: that cell runs again.
    cell = so.cell_path(copy, 3)
    record = json.loads(cell.read_text())
    record["rows"][0]["payoff"] = 0.5
    cell.write_text(json.dumps(record))
    edited = run_study(spec, copy, executor="inline", resume=True)
    assert edited.ran == [3]
    for name in ("results.csv", "cells.csv"):
        assert (copy / name).read_bytes() == (out / name).read_bytes()


@pytest.mark.slow
def test_a_killed_study_resumes_where_it_stopped(tiny, tmp_path):
    path, out = tiny
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "learning.cli", "study", path, "--out", killed, "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill reaches the pool worker too
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((killed / "cells").glob("c*.json"))) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    stored = sorted(int(p.stem[1:]) for p in (killed / "cells").glob("c*.json"))
    assert 2 <= len(stored) < 8, stored
    result = run_study(load_study(path), killed, executor="inline", resume=True)
    assert sorted(result.ran) == sorted(set(range(8)) - set(stored))
    assert result.reused == stored
    assert (killed / "results.csv").read_bytes() == (out / "results.csv").read_bytes()


# -- game checks ------------------------------------------------------------------------------


class _Scripted:
    """A backend replaying given true poses (units, rad)."""

    name = "scripted"

    def __init__(self, poses):
        self.config = GameConfig()
        self.poses = list(poses)

    def reset(self, invader, guard):
        return self.step(0.0, 0.0)

    def step(self, invader_omega, guard_omega):
        ix, iy, gx, gy = self.poses.pop(0)
        state = GameState(Pose(ix, iy, 0.0), Pose(gx, gy, 0.0))
        return Observation(state, state)

    def use_rng(self, rng):
        pass

    def chassis(self):
        return None  # no bodies: only the pose checks apply

    def close(self):
        pass


@pytest.mark.parametrize(
    "bad, phrase",
    [
        ((float("nan"), 5.0, 5.0, 25.0), "invader pose is not finite"),
        ((5.0, 5.0, 31.0, 25.0), "guard at (31.000, 25.000) is outside [0, 30]^2"),
        ((5.0, -0.5, 5.0, 25.0), "invader at (5.000, -0.500) is outside"),
    ],
)
def test_checked_backend_stops_a_bad_game(bad, phrase):
    good = (5.0, 5.0, 5.0, 25.0)
    backend = CheckedBackend(_Scripted([good, good, bad]), max_tilt_deg=30.0, first_game=7)
    backend.reset(Pose(5, 5, 0), Pose(5, 25, 0))
    backend.step(0.0, 0.0)
    with pytest.raises(GameCheckError) as err:
        backend.step(0.0, 0.0)
    assert str(err.value) == f"game 7, step 2: {phrase}" or phrase in str(err.value)
    assert str(err.value).startswith("game 7, step 2: ")


def test_checked_backend_changes_nothing():
    from sim.core.game import play_game
    from sim.core.policies import FixedInvader, Guard

    config = GameConfig()
    args = (FixedInvader(config, "ne"), Guard(config, "optimal"), Pose(5, 5, 0), Pose(5, 25, 0))
    plain = play_game(KinematicBackend(config), *args)
    checked = play_game(CheckedBackend(KinematicBackend(config), 30.0), *args)
    assert plain == checked


def test_check_record():
    traj = np.zeros((3, 8))
    traj[:, :6] = [5.0, 5.0, 0.0, 5.0, 25.0, 0.0]
    check_record(GameRecord(traj, "timeout", 15.8, 2, 0.01), 30.0, 1)
    traj[1, 3] = 30.5
    with pytest.raises(GameCheckError, match="game 4: a robot left the arena"):
        check_record(GameRecord(traj, "timeout", 15.8, 2, 0.01), 30.0, 4)
    traj[1, 3] = np.nan
    with pytest.raises(GameCheckError, match="non-finite"):
        check_record(GameRecord(traj, "timeout", 15.8, 2, 0.01), 30.0, 4)


@pytest.mark.slow
def test_a_tipped_robot_fails_its_cell_loudly_and_only_its_cell(run_cli, tmp_path, capsys):
    """A tilt limit below the start-up pitch (about 1 degree) trips the tipped-over check."""
    text = """\
checks = { max_tilt_deg = 0.5 }
train = { epochs = 10 }
[base]
time_limit = 3
[measure]
frozen = { games = 2 }
[[sweep]]
name = "robots"
axes = { floor_friction = [0.7] }
[[sweep]]
name = "model"
set = { backend = "kinematic" }
"""
    out = tmp_path / "out"
    code, _, err = run_cli(["study", write(tmp_path, text), "--out", out, "--workers", "1"])
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("territory study: failed: cell 0 ")
    assert "sweep robots: floor_friction=0.7" in lines[0] and "seed " in lines[0]
    assert "tipped over: tilted" in lines[0] and "> 0.5 deg" in lines[0]
    table = rows(out / "results.csv")
    assert {r["cell"] for r in table} == {"1"}  # the failed cell left no rows
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["complete"] and summary["failures"][0]["cell"] == 0
    assert not so.cell_path(out, 0).exists() and so.cell_path(out, 1).exists()


@pytest.mark.slow
def test_bench_sweep_smoke():
    from scripts.bench import sweep

    f = sweep.run(cells=2, games=1, workers=(1, 2), time_limit=2.0, backend="kinematic")
    assert f["identical_tables"] and set(f["wall_s"]) == {1, 2} and f["ratio"] > 0
