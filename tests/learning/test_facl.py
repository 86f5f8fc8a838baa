"""The fuzzy actor-critic: its pieces, compiled-vs-plain identity, training, table files."""

import json
import math

import numpy as np
import pytest

from learning.facl import (
    ACInvader,
    FACLConfig,
    decide,
    heading_memberships,
    new_ac_workspace,
)
from learning.fuzzy import default_rule_base
from learning.kernels.pair import CompiledACGames
from learning.presets import preset
from learning.qtable import ACTable, QTableError, load_qtable, save_qtable
from learning.train.config import TrainingConfig
from learning.train.invader import reach_test
from learning.train.run import run_simulation, run_training
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import GUARDS, Guard, Pose
from sim.util.validate import ConfigError

C = GameConfig()
RB = default_rule_base()
FACL = TrainingConfig(guard="optimal", runs=2, epochs=15, seed=3, learner="facl")


@pytest.mark.parametrize("phi", [0.0, 0.3, math.pi, -2.0, 7.0, 2 * math.pi - 1e-12])
def test_heading_memberships_are_a_circular_partition(phi):
    hidx, hw = np.zeros(2, dtype=np.int64), np.zeros(2)
    m = heading_memberships(phi, 8, hidx, hw)
    assert m == 2 and hw.sum() == pytest.approx(1.0) and np.all(hw >= 0)
    # The weighted centre points along phi (the two sets bracket it).
    centres = hidx * 2 * math.pi / 8
    s, c = np.sum(hw * np.sin(centres)), np.sum(hw * np.cos(centres))
    assert abs(math.remainder(math.atan2(s, c) - phi, 2 * math.pi)) < math.pi / 8 + 1e-9
    assert heading_memberships(phi, 1, hidx, hw) == 1 and hw[0] == 1.0


def test_the_initial_actor_heads_for_the_territory():
    actor, critic = FACLConfig().new_tables(RB)
    assert critic.shape == (225, 8) and not critic.any()
    # Each rule's heading is its angle set's centre: the line of sight to the territory.
    assert np.array_equal(actor.reshape(9, 25)[:, 0], RB.theta_centres)
    assert not FACLConfig(init="zero").new_tables(RB)[0].any()


@pytest.mark.parametrize("guard", sorted(GUARDS))
@pytest.mark.parametrize("compiled_steps", [False, True])
def test_a_learning_game_is_identical_compiled_and_plain(guard, compiled_steps):
    cfg = FACLConfig()
    f = cfg.factors(0)
    i0, g0 = Pose(8.0, 10.0, 0.3), Pose(3.0, 24.0, 0.0)
    fast_tables = cfg.new_tables(RB)
    fast = CompiledACGames(cfg.heading_sets, C).play(
        GUARDS[guard], i0, g0, *fast_tables, f, np.random.default_rng(7), record=True
    )[3]
    plain_tables = cfg.new_tables(RB)
    invader = ACInvader(*plain_tables, RB, f, C, np.random.default_rng(7), compiled=compiled_steps)
    plain = play_game(KinematicBackend(C), invader, Guard(C, guard), i0, g0)
    assert fast == plain and fast.payoff == plain.payoff
    for a, b in zip(fast_tables, plain_tables, strict=True):
        assert np.array_equal(a, b)
    assert fast_tables[1].any()  # the critic learned


def test_decisions_are_held_for_hold_steps():
    cfg = FACLConfig(hold=50)
    rec = CompiledACGames(cfg.heading_sets, C).play(
        GUARDS["optimal"], Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0), *cfg.new_tables(RB),
        cfg.factors(0), np.random.default_rng(1), record=True,
    )[3]  # fmt: skip
    # While the held heading is being turned to, the turn rate only changes sign or stops:
    # a new heading can appear only on a decision step (every 50th).
    w = rec.trajectory[:-1, 6]
    changes = np.flatnonzero(np.diff(np.sign(w)) != 0) + 1
    assert rec.steps > 100 and changes.size > 0
    starts = [k for k in changes if w[k] != 0.0 and w[k - 1] == 0.0]
    assert all(k % 50 == 0 for k in starts)


def test_a_short_training_is_identical_compiled_and_plain():
    seed = np.random.SeedSequence(3)
    fast = run_simulation(FACL, 0, seed, engine="compiled")
    plain = run_simulation(FACL, 0, seed, engine="plain")
    assert np.array_equal(fast.test_payoffs, plain.test_payoffs)
    assert np.array_equal(fast.q, plain.q) and np.array_equal(fast.critic, plain.critic)
    assert fast.final_test == plain.final_test and fast.steps == plain.steps


def test_golden_training_run():
    # Pinned numbers: a change to the learner, its defaults or the game shows up here.
    result = run_training(FACL, workers=2)
    assert result.final_payoffs.tolist() == pytest.approx(GOLDEN_FINALS, abs=1e-12)
    assert result.simulations[0].steps == GOLDEN_STEPS


GOLDEN_FINALS = [4.4905159421975505, 4.4531854997833555]
GOLDEN_STEPS = 29322


def test_training_is_worker_independent_and_seeded():
    a = run_training(FACL, workers=1)
    b = run_training(FACL, workers=2)
    assert np.array_equal(a.curves, b.curves)
    assert not np.array_equal(a.simulations[0].q, a.simulations[1].q)


def test_the_improved_preset_is_the_actor_critic():
    cfg = preset("improved", guard="optimal")
    assert cfg.learner == "facl" and cfg.facl == FACLConfig()
    assert preset("paper", guard="optimal").learner == "fql"
    assert TrainingConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize(
    "field, value",
    [
        ("hold", 0),
        ("lam", 1.5),
        ("gamma", -0.1),
        ("heading_sets", 0),
        ("init", "up"),
        ("inputs", "guard"),
        ("defuzz", "median"),
    ],
)
def test_bad_settings_are_refused(field, value):
    with pytest.raises(ConfigError, match=field):
        FACLConfig(**{field: value})


def _trained_table(tmp_path):
    result = run_training(FACL, workers=1)
    path = tmp_path / "ac.npz"
    save_qtable(path, result.config.table(result.simulations[0], {"run": 0}))
    return result, path


def test_a_table_file_replays_its_training_payoff(tmp_path, run_cli):
    result, path = _trained_table(tmp_path)
    table = load_qtable(path)
    assert isinstance(table, ACTable) and table.meta["run"] == 0
    assert np.array_equal(table.actor, result.simulations[0].q)
    code, out, err = run_cli(["play", "--invader", "fql", "--qtable", path, "--json",
                              "--out", tmp_path / "play"])  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["payoff"] == result.final_payoffs[0]
    assert reach_test(table) == result.reach_payoffs[0]


def _rewrite_meta(src, dst, **changes):
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta.update(changes)
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(dst, **arrays)


@pytest.mark.parametrize(
    "changes, phrase",
    [
        ({"learner": "sarsa"}, "learner 'sarsa' is unknown"),
        ({"learner_version": 9}, "facl version 9 is not supported"),
        ({"facl": {"hold": 5}}, "metadata facl"),
        ({"facl": {"schedule": {}, "heading_sets": 4}}, "heading sets need"),
    ],
)
def test_a_table_of_an_unknown_learner_or_version_is_refused(tmp_path, changes, phrase):
    _, path = _trained_table(tmp_path)
    bad = tmp_path / "bad.npz"
    _rewrite_meta(path, bad, **changes)
    with pytest.raises(QTableError, match=phrase):
        load_qtable(bad)


def test_train_cli_with_the_learner_option(run_cli, tmp_path):
    out = tmp_path / "t"
    args = ["train", "--guard", "optimal", "--learner", "facl", "--runs", "2", "--epochs", "5"]
    code, stdout, err = run_cli([*args, "--out", out, "--json"])
    assert code == 0, err
    summary = json.loads(stdout)
    # --learner alone picks that learner's preset: the label says what trained.
    assert summary["learner"] == "facl" and summary["preset"] == "improved"
    assert isinstance(load_qtable(out / "run-01" / "qtable.npz"), ACTable)
    code, _, err = run_cli([*args, "--alpha-decay", "0.9", "--out", tmp_path / "u"])
    assert code == 2 and "--alpha-decay: only for the fql learner" in err
    code, _, err = run_cli([*args, "--preset", "paper", "--out", tmp_path / "v"])
    assert code == 2 and "--learner facl: the paper preset is the fql learner" in err
    assert not (tmp_path / "v").exists()


def test_a_study_plays_an_actor_critic_table_and_learns_with_its_learner(tmp_path, run_cli):
    _, path = _trained_table(tmp_path)
    head = f'name = "s"\nqtable = "{path}"\n[base]\nbackend = "kinematic"\nguard = "optimal"\n'
    study = tmp_path / "s.toml"
    online = 'online = { games = 3, warm_start = true, learner = "improved" }\n'
    study.write_text(head + "[measure]\nfrozen = { games = 2 }\n" + online)
    code, _, err = run_cli(["study", study, "--out", tmp_path / "so", "--workers", "1"])
    assert code == 0, err
    summary = json.loads((tmp_path / "so" / "summary.json").read_text())
    assert summary["finished"] == 2 and summary["failed"] == 0 and summary["games"] == 5
    bad = tmp_path / "bad.toml"
    bad.write_text(head + "[measure]\nonline = { games = 3, warm_start = true }\n")
    code, _, err = run_cli(["study", bad, "--out", tmp_path / "b"])
    assert code == 2 and "the table is a facl table" in err, err


def test_the_compiled_player_refuses_tables_that_do_not_fit_its_workspace():
    games = CompiledACGames(8, C)
    actor, critic = FACLConfig(heading_sets=4).new_tables(RB)
    with pytest.raises(ValueError, match="do not fit"):
        games.play(0, Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0), actor, critic,
                   FACLConfig().greedy(), np.random.default_rng(0))  # fmt: skip


@pytest.mark.parametrize(("defuzz", "tolerance"), [("arithmetic", 1e-9), ("circular", 0.01)])
@pytest.mark.parametrize(
    ("inputs", "invader"),
    [("territory", "straight"), ("interception", "ne"), ("radius-aware", "ne-r")],
)
def test_the_angle_input_looks_at_its_point_and_a_line_of_sight_actor_plays_its_strategy(
    inputs, invader, defuzz, tolerance
):
    # An actor whose every rule heads at its angle set's centre outputs the angle input itself
    # (triangular sets interpolate a linear function exactly; the circular mean of unit vectors
    # pi / 4 apart within 0.008 rad): on each kind of input, that is the analytic invader
    # steering to the same point.
    from sim.core.inputs import INPUT_KINDS, aimed_inputs, state_inputs
    from sim.core.policies import FIXED_INVADERS, fixed_invader_heading

    config = FACLConfig(inputs=inputs, defuzz=defuzz)
    actor, critic = config.new_tables(RB)
    f = config.greedy()
    assert f.inputs == INPUT_KINDS.index(inputs)
    p = GameConfig().kernel()
    ws = new_ac_workspace(RB.n_rules, config.heading_sets)
    rng = np.random.default_rng(0)
    for _ in range(200):
        ix, iy, gx, gy = rng.uniform(1.0, 49.0, 4)
        heading = decide(actor, critic, RB, f, ix, iy, 0.0, gx, gy, p, ws, rng, False)
        expected = fixed_invader_heading(FIXED_INVADERS[invader], ix, iy, gx, gy, p)
        assert abs(math.remainder(heading - expected, 2 * math.pi)) < tolerance
        theta, d1, d2 = aimed_inputs(f.inputs, ix, iy, gx, gy, p, 20.0)
        assert (d1, d2) == state_inputs(ix, iy, gx, gy, 0.0, 0.0, 20.0)[1:]
        assert 0.0 <= theta < 2 * math.pi


def test_a_zero_actor_heads_east_on_any_inputs_and_output():
    # The start that is no analytic strategy: every rule at heading 0.
    from sim.core.inputs import INPUT_KINDS

    p = GameConfig().kernel()
    rng = np.random.default_rng(1)
    for inputs in INPUT_KINDS:
        for defuzz in ("arithmetic", "circular"):
            config = FACLConfig(inputs=inputs, defuzz=defuzz, init="zero")
            actor, critic = config.new_tables(RB)
            ws = new_ac_workspace(RB.n_rules, config.heading_sets)
            for _ in range(20):
                ix, iy, gx, gy = rng.uniform(1.0, 49.0, 4)
                f = config.greedy()
                assert decide(actor, critic, RB, f, ix, iy, 0.0, gx, gy, p, ws, rng, False) == 0.0


def test_the_guard_takes_aimed_inputs_and_the_circular_output():
    # The guard computes its own aimed inputs (learning.guard.guard_decide: the bearing from
    # the guard to the pair's point), so its settings take any input kind and either output;
    # a kind that is none of them is refused by name.
    from learning.fql import CIRCULAR
    from learning.train.guard import GuardTrainingConfig
    from sim.core.inputs import INPUT_KINDS

    facl = FACLConfig(init="zero", inputs="radius-aware", defuzz="circular")
    f = GuardTrainingConfig(learner="facl", facl=facl, frame="global").guard_greedy()
    assert (f.inputs, f.defuzz) == (INPUT_KINDS.index("radius-aware"), CIRCULAR)
    with pytest.raises(ConfigError, match=r"^inputs: "):
        FACLConfig(inputs="the-invader")
