"""Careless and hostile input: one line and exit 2 (or the right result), in seconds, and
nothing written that should not be."""

import errno
import json
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from learning.fuzzy import default_rule_base
from learning.qtable import QTable, save_qtable
from sim.util import atomic

ROOT = __import__("pathlib").Path(__file__).resolve().parents[3]


def one_line_refusal(code, err):
    return code == 2 and err.count("\n") == 1 and "Traceback" not in err


def assert_every_table_command_refuses(run_cli, path, phrase, out):
    """play, evaluate and online all refuse the table file ``path`` in one line with ``phrase``."""
    for args in (
        ["play", "--invader", "fql", "--qtable", path],
        ["evaluate", "--qtable", path, "--guard", "optimal", "--games", "1"],
        ["online", "--guard", "optimal", "--backend", "kinematic", "--qtable-init", path],
    ):
        code, _, err = run_cli([*args, "--out", out])
        assert one_line_refusal(code, err) and phrase in err


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    path = tmp_path_factory.mktemp("t") / "q.npz"
    save_qtable(path, QTable.zeros())
    return path


@pytest.mark.parametrize(
    "args",
    [
        ["play", "--invader-heading=1e17"],
        ["play", "--guard-heading=-1e300"],
        ["play", "--backend", "physics", "--heading-noise", "3"],
    ],
)
def test_huge_angles_end_in_seconds(run_cli, tmp_path, args):
    start = time.perf_counter()
    code, out, _ = run_cli([*args, "--out", tmp_path / "o", "--json"])
    assert code == 0 and json.loads(out)["outcome"] in ("captured", "reached", "timeout")
    assert time.perf_counter() - start < 30


@pytest.mark.parametrize(
    "args, phrase",
    [
        (["play", "--backend", "physics", "--position-noise", "1e308"], "--position-noise"),
        (["play", "--backend", "physics", "--heading-noise", "1e9"], "--heading-noise"),
        (["train", "--guard", "optimal", "--runs", "1000000000"], "runs: must be an integer in"),
        (["train", "--guard", "optimal", "--epochs", "1000000000000"], "epochs"),
        (["online", "--guard", "optimal", "--games", "1000000000"], "games"),
        (["online", "--guard", "optimal", "--replicates", "1000000000"], "replicates"),
        (["evaluate", "--qtable", "Q", "--guard", "optimal", "--games", "10000000000"], "games"),
        (["online", "--guard", "optimal", "--workers", "2"], "--workers: only with --replicates"),
    ],
)
def test_sizes_and_noise_have_upper_bounds(run_cli, tmp_path, table, args, phrase):
    args = [str(table) if a == "Q" else a for a in args]
    code, _, err = run_cli([*args, "--out", tmp_path / "o"])
    assert one_line_refusal(code, err) and phrase in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("meta", ["[]", "5", '"text"'])
def test_qtable_metadata_that_is_not_an_object_is_refused(run_cli, tmp_path, meta):
    rb = default_rule_base()
    path = tmp_path / "bad.npz"
    np.savez(
        path,
        q=np.zeros((rb.n_rules, rb.n_actions)),
        theta_centres=rb.theta_centres,
        d_centres=rb.d_centres,
        actions=rb.actions,
        meta=np.array(meta),
    )
    assert_every_table_command_refuses(run_cli, path, "not a JSON object", tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_every_command_plays_only_the_games_rule_base(run_cli, tmp_path):
    rb = default_rule_base()
    odd = rb._replace(actions=np.array([0.0, 1.0]), d_centres=rb.d_centres * 1e298)
    path = tmp_path / "odd.npz"
    save_qtable(path, QTable(np.zeros((odd.n_rules, 2)), odd))
    assert_every_table_command_refuses(run_cli, path, "rule base", tmp_path / "o")


def test_evaluate_and_play_do_not_write_over_other_runs(run_cli, tmp_path, table):
    train = tmp_path / "train"
    assert (
        run_cli(["train", "--guard", "optimal", "--runs", "1", "--epochs", "2", "--out", train])[0]
        == 0
    )
    before = {p: p.read_bytes() for p in train.rglob("*") if p.is_file()}
    for args in (
        ["evaluate", "--qtable", table, "--guard", "optimal", "--games", "1"],
        ["play"],
    ):
        code, _, err = run_cli([*args, "--out", train])
        assert one_line_refusal(code, err) and "holds a training run" in err
    assert {p: p.read_bytes() for p in train.rglob("*") if p.is_file()} == before


def test_output_errors_are_one_line_and_leave_nothing(run_cli, tmp_path, monkeypatch):
    (tmp_path / "file").write_text("mine")
    for out in (tmp_path / "file", "/proc/no/such/dir"):
        code, _, err = run_cli(["play", "--out", out])
        assert one_line_refusal(code, err) and str(out) in err
    code, _, err = run_cli(["play", "--out", tmp_path / "p", "--record", "/proc/no/x.gif"])
    assert one_line_refusal(code, err) and "--record" in err

    real = atomic.write_json

    def full_disk(path, obj):
        if str(path).endswith("summary.json"):
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, obj)

    monkeypatch.setattr(atomic, "write_json", full_disk)
    code, _, err = run_cli(["play", "--out", tmp_path / "full"])
    assert one_line_refusal(code, err) and "No space left on device" in err
    assert not (tmp_path / "full").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".staged")]


def test_gym_refuses_what_is_not_an_action_or_a_setting():
    gym = pytest.importorskip("gymnasium")
    from sim.envs.gymnasium import GuardingTerritoryEnv

    env = GuardingTerritoryEnv()
    env.reset(seed=1)
    for bad in (3.7, "3", True, 8, -1):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    env.step(np.int64(3))
    env.step(np.array(2))
    for kwargs, phrase in (
        ({"physics": 123}, "physics: must be a PhysicsParams"),
        ({"physics": __import__("sim.physics", fromlist=["x"]).PhysicsParams()}, "only with"),
        ({"invader_start": (20.0, 15.0)}, "inside the territory"),
        ({"guard_start": (5.5, 5.0)}, "capture distance"),
    ):
        with pytest.raises(ValueError, match=phrase):
            GuardingTerritoryEnv(**kwargs)
    continuous = GuardingTerritoryEnv(action="continuous")
    continuous.reset(seed=2, options={"invader_start": (5.0, 5.0, 1e17)})
    start = time.perf_counter()
    continuous.step(np.array([1e12]))  # headings of any size, in constant time
    assert time.perf_counter() - start < 1
    assert gym is not None


ORPHAN_STUDY = """\
name = "orphans"
seed = 2
replicates = 4

[base]
backend = "physics"

[measure]
frozen = { games = 6 }
"""


@pytest.mark.slow
@pytest.mark.physics
def test_killing_a_study_or_a_physics_training_leaves_no_worker(
    tmp_path, table, orphans_after_kill
):
    study = tmp_path / "orphans.toml"
    study.write_text(f'qtable = "{table}"\n' + ORPHAN_STUDY)
    cli = [sys.executable, "-m", "learning.cli"]
    left = orphans_after_kill(
        [*cli, "study", str(study), "--workers", "2", "--out", str(tmp_path / "s")], ROOT
    )
    assert left == set()
    train = ["train", "--guard", "optimal", "--backend", "physics", "--runs", "2", "--epochs", "50"]
    left = orphans_after_kill([*cli, *train, "--workers", "2", "--out", str(tmp_path / "t")], ROOT)
    assert left == set()


# -- fuzz: every subcommand, any argument vector ------------------------------------------------

NUMBERS = st.one_of(
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["nan", "inf", "-inf", "1e308", "-0", "1,2", "1,2,3", ",", "x", ""]),
)
OPTIONS = {
    "play": ["--invader-start", "--guard-start", "--invader-heading", "--seed", "--guard"],
    "train": ["--runs", "--epochs", "--seed", "--alpha-decay", "--guard"],
    "evaluate": ["--games", "--seed", "--guard", "--workers"],
    "online": ["--games", "--seed", "--replicates", "--guard"],
    "tune": ["--trials", "--seed", "--timeout", "--starts", "--workers"],
}


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    command=st.sampled_from(sorted(OPTIONS)),
    picks=st.lists(st.tuples(st.integers(0, 4), NUMBERS), min_size=1, max_size=3),
)
def test_fuzzed_arguments_end_in_0_or_2_without_a_traceback(
    run_cli, tmp_path, table, command, picks
):
    args = [command]
    for k, value in picks:
        options = OPTIONS[command]
        args += [f"{options[k % len(options)]}={value}"]
    if command in ("train", "online") and not any(a.startswith("--guard") for a in args):
        args += ["--guard", "optimal"]
    if command == "evaluate":
        args += ["--qtable", str(table)]
        if not any(a.startswith("--guard") for a in args):
            args += ["--guard", "optimal"]
    # Small real work only: a size that passes the checks is capped here, not run.
    args += ["--runs=1", "--epochs=1"] if command == "train" else []
    args += ["--games=1", "--backend=kinematic"] if command == "online" else []
    args += ["--games=1"] if command == "evaluate" else []
    tiny = ["--space=facl", "--trials=1", "--runs=1", "--epochs=1", "--starts=1", "--workers=1"]
    args += tiny if command == "tune" else []
    start = time.perf_counter()
    code, _, err = run_cli([*args, "--out", tmp_path / "fuzz"])
    assert code in (0, 2), err
    assert "Traceback" not in err and (code == 0 or err.count("\n") == 1)
    assert time.perf_counter() - start < 20


@pytest.mark.slow
def test_two_trainings_into_one_directory_are_one_too_many(run_cli, tmp_path):
    out = tmp_path / "t"
    args = ["train", "--guard", "optimal", "--backend", "physics", "--runs", "1", "--epochs", "8"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "learning.cli", *args, "--out", str(out)], cwd=ROOT
    )
    try:
        deadline = time.monotonic() + 60.0
        while not (out / "training.json").is_file() and time.monotonic() < deadline:
            time.sleep(0.05)
        code, _, err = run_cli([*args, "--out", out])
        assert one_line_refusal(code, err) and "another process is running a training run" in err
    finally:
        assert proc.wait() == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 1 and summary["epochs"] == 8


ANY_VALUE = st.one_of(
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=3),
    st.booleans(),
    st.none(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
)


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(["discrete", "continuous"]),
    action=ANY_VALUE,
    start=st.one_of(st.none(), st.tuples(ANY_VALUE, ANY_VALUE)),
)
def test_fuzzed_gym_calls_work_or_raise_a_value_error(kind, action, start):
    gym = pytest.importorskip("gymnasium")
    import sim.envs.gymnasium  # registers the environment

    env = gym.make(sim.envs.gymnasium.ENV_ID, action=kind).unwrapped
    begin = time.perf_counter()
    try:
        env.reset(seed=0, options=None if start is None else {"invader_start": start})
        env.step(action)
    except ValueError:
        pass  # the documented refusal (ConfigError is one)
    assert time.perf_counter() - begin < 5


def test_a_json_file_as_a_table_names_what_was_expected(run_cli, tmp_path):
    summary = tmp_path / "summary.json"
    summary.write_text('{"payoff": 4.0}\n')
    assert_every_table_command_refuses(
        run_cli, summary, "not a Q-table .npz file (it holds JSON or text)", tmp_path / "o"
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "args, hint",
    [
        (["play", "--seeed", "3"], "--seeed: did you mean --seed?"),
        (["train", "--guard", "optimal", "--jsn"], "--jsn: did you mean --json?"),
        (["play", "--invader", "nee"], "invalid choice: 'nee'"),
        (["plya"], "(did you mean play?)"),
    ],
)
def test_a_misspelled_option_or_choice_suggests_the_closest(run_cli, tmp_path, args, hint):
    code, out, err = run_cli([*args, "--out", tmp_path / "o"] if args != ["plya"] else args)
    assert one_line_refusal(code, err) and hint in err and out == ""
    assert "did you mean" in err
    assert not (tmp_path / "o").exists()


def test_an_unknown_word_gets_no_made_up_suggestion(run_cli):
    code, _, err = run_cli(["play", "--zzzzzz"])
    assert one_line_refusal(code, err) and "did you mean" not in err


def test_evaluate_refuses_to_replace_an_evaluation_without_force(run_cli, tmp_path, table):
    args = ["evaluate", "--qtable", table, "--guard", "optimal", "--games", "1", "--json"]
    out = tmp_path / "ev"
    assert run_cli([*args, "--out", out])[0] == 0
    before = (out / "games.csv").read_text()
    assert before.splitlines()[1].startswith("1,")  # games numbered from 1, as online's
    code, _, err = run_cli([*args, "--seed", "5", "--out", out])
    assert one_line_refusal(code, err) and "--out" in err and "--force" in err
    assert (out / "games.csv").read_text() == before
    assert run_cli([*args, "--seed", "5", "--out", out, "--force"])[0] == 0


def test_messages_name_the_options_as_typed(run_cli, tmp_path):
    online = ["online", "--guard", "optimal", "--games", "2", "--json"]
    assert run_cli([*online, "--out", tmp_path / "s"])[0] == 0
    code, _, err = run_cli([*online, "--out", tmp_path / "s"])
    assert one_line_refusal(code, err) and err.split("error: ")[1].startswith("--out: ")
    assert "--resume" in err and "resume=True" not in err
    code, _, err = run_cli([*online, "--resume", "--out", tmp_path / "none"])
    assert one_line_refusal(code, err) and err.split("error: ")[1].startswith("--resume: ")


def test_a_new_run_into_occupied_replicates_says_occupied_not_resume(run_cli, tmp_path):
    online = ["online", "--guard", "optimal", "--games", "2", "--replicates", "2", "--json"]
    assert run_cli([*online, "--out", tmp_path / "r"])[0] == 0
    code, _, err = run_cli([*online, "--seed", "9", "--out", tmp_path / "r"])
    assert one_line_refusal(code, err)
    assert "--out: " in err and "already holds replicate sessions" in err and "resume:" not in err
