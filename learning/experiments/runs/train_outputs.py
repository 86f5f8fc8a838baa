"""What training (train-test) leaves on disk: tables, curves, summary and figures.

Layout of a training directory::

    training.json         the TrainingConfig (identifies the training run; checked before reuse)
    run-NN/qtable.npz     final Q-table of simulation NN (the only .npz files of a training run)
    test_payoffs.csv      run, epoch, payoff, outcome of every test game
    summary.json          headline numbers (TrainingResult.summary; trained anywhere in the
                          arena: the regret on the arena and contested starts)
    first_test_epoch.png  run 00's first test game (paper Fig. 8/12)
    final_test_epoch.png  run 00's last test game (paper Fig. 9/13)
    payoff_curve.png      mean test payoff +- 1 std with the NE benchmark (paper Fig. 10/14)
    regret_map.png        trained anywhere in the arena: run 00's regret to the best analytic
                          invader over the invader's start, for four guard starts

Every file is written atomically.
"""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra import outdir
from learning.qtable import save_qtable
from learning.train.config import TrainingConfig, TrainingResult
from sim.core.config import GameConfig
from sim.core.rules import OUTCOME_NAMES
from sim.util import atomic
from sim.util.stats import sample_sd
from sim.util.validate import ConfigError, brief_differences, difference_lines

MARKER = outdir.TRAINING
_OWN_FILES = (
    MARKER,
    "test_payoffs.csv",
    "summary.json",
    "first_test_epoch.png",
    "final_test_epoch.png",
    "payoff_curve.png",
    "regret_map.png",
)


def prepare_training_dir(
    out: Path, config: TrainingConfig, force: bool, resume: bool = False
) -> None:
    """Check that ``out`` may receive this training run; raise :class:`ConfigError` if not.

    An empty or missing directory, or one holding the same training run (same
    ``training.json``), is fine. One holding a different training run or other files is
    refused unless ``force``; then the old run's own files (never anything else) are removed
    first. ``resume`` needs the same training run there (its marker is written first thing).
    """
    if resume:
        _check_resume(out, config)
        return
    if not out.exists():
        return
    if not out.is_dir():
        raise ConfigError(f"--out: {out} exists and is not a directory")
    entries = list(out.iterdir())
    if not entries:
        return
    marker = out / MARKER
    same = False
    if marker.is_file():
        try:
            # Through JSON on both sides: tuples come back as lists.
            same = json.loads(marker.read_text()) == json.loads(json.dumps(config.to_dict()))
        except (OSError, json.JSONDecodeError):
            same = False
    if same:
        return
    if not force:
        what = (
            "a different training run" if marker.is_file() else "files that are not a training run"
        )
        raise ConfigError(
            f"--out: {out} holds {what}; choose another directory or pass --force to replace it"
        )
    for entry in entries:
        if entry.name in _OWN_FILES and entry.is_file():
            entry.unlink()
        elif entry.is_dir() and entry.name.startswith("run-") and entry.name[4:].isdigit():
            shutil.rmtree(entry)


def _check_resume(out: Path, config: TrainingConfig) -> None:
    marker = out / MARKER
    if not marker.is_file():
        raise ConfigError(f"--resume: {out} holds no training run; nothing to resume")
    try:
        stored = json.loads(marker.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError(f"--resume: {marker} is unreadable ({err})") from None
    lines = difference_lines(stored, json.loads(json.dumps(config.to_dict())))
    if lines:
        raise ConfigError(
            f"--resume: {out} holds a different training run ({brief_differences(lines)})"
        )


def start_training_dir(out: Path, config: TrainingConfig, resume: bool) -> None:
    """Write the marker first (a killed run can be resumed); a new run drops stored runs."""
    if not resume:
        for entry in out.glob("run-*/simulation.npz"):
            entry.unlink()
    atomic.write_json(out / MARKER, config.to_dict())


def write_training(
    result: TrainingResult, out: Path, game: GameConfig | None = None
) -> dict[str, Any]:
    """Write every output of a finished training run to ``out``; return the summary (with paths)."""
    from sim.plotting import (  # matplotlib: only once there is a result
        plot_game,
        plot_team_game,
    )

    game = game or GameConfig()
    cfg = result.config
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_json(out / MARKER, cfg.to_dict())
    qtables = []
    for sim in result.simulations:
        path = out / f"run-{sim.index:02d}" / "qtable.npz"
        meta = {
            "trained_by": "territory train",
            "training": cfg.to_dict(),
            "run": sim.index,
            "seed": cfg.seed,
            "epochs": cfg.epochs,
            "guard": cfg.guard,
            "final_test_payoff": float(sim.test_payoffs[-1]),
        }
        save_qtable(path, cfg.table(sim, meta))
        qtables.append(str(path))
    _write_curves(result, out / "test_payoffs.csv")
    sim0 = result.simulations[0]
    label = f"{cfg.label} invader vs {cfg.guard} guard, run 00"
    plot = plot_game
    if cfg.teams != "1v1":
        label = (
            f"{cfg.teams}: {cfg.label} invaders (one shared table) vs {cfg.guard} guards, run 00"
        )
        plot = plot_team_game
    plot(sim0.first_test, game, out / "first_test_epoch.png", title=f"{label}, epoch 1")
    plot(sim0.final_test, game, out / "final_test_epoch.png", title=f"{label}, epoch {cfg.epochs}")
    plot_payoff_curve(result, out / "payoff_curve.png")
    files = {
        "curves": str(out / "test_payoffs.csv"),
        "first_test_epoch": str(out / "first_test_epoch.png"),
        "final_test_epoch": str(out / "final_test_epoch.png"),
        "payoff_curve": str(out / "payoff_curve.png"),
    }
    regret = _arena_regret(result, game)
    if regret:
        files["regret_map"] = str(_regret_map(result, out / "regret_map.png", game))
    summary = {**result.summary(), **regret, "qtables": qtables, "files": files}
    atomic.write_json(out / "summary.json", summary)
    return summary


def _arena_regret(result: TrainingResult, game: GameConfig) -> dict[str, Any]:
    """A run trained anywhere in the arena is judged there: its regret on arena and contested.

    Per docs/rules.md §8, against the NE-based and the radius-aware guard, to the best analytic
    invader per start (each table played greedily on the model; mean and 95 % interval over the
    runs). Empty for the paper's region and for teams (judged by ``territory league``).
    """
    import os

    from learning.experiments.judge.regret import runs_regret

    cfg = result.config
    if not cfg.region.anywhere or cfg.teams != "1v1":
        return {}
    tables = [cfg.table(sim) for sim in result.simulations]
    return {"regret": runs_regret(tables, game=game, workers=os.cpu_count() or 1)}


def _regret_map(result: TrainingResult, path: Path, game: GameConfig) -> Path:
    """Run 00's regret over the invader's start against the training guard, or ``optimal``."""
    from learning.experiments.judge.regret import REGRET_GUARDS, plot_regret_map
    from sim.core.policies import GUARDS

    cfg = result.config
    guard = cfg.guard if cfg.guard in GUARDS else REGRET_GUARDS[0]
    title = f"{cfg.label} invader ({cfg.preset}, run 00): regret over its start vs {guard}"
    plot_regret_map(cfg.table(result.simulations[0]), guard, path, title=title, game=game)
    return path


def _write_curves(result: TrainingResult, path: Path) -> None:
    buf = io.StringIO()
    team = result.config.teams != "1v1"
    # A team game's payoff is the team payoff; its outcome, how many invaders reached.
    buf.write("run,epoch,payoff,reached\n" if team else "run,epoch,payoff,outcome\n")
    for sim in result.simulations:
        for j, (value, code) in enumerate(zip(sim.test_payoffs, sim.test_outcomes, strict=True)):
            outcome = int(code) if team else OUTCOME_NAMES[code]
            buf.write(f"{sim.index},{j + 1},{value:.17g},{outcome}\n")
    atomic.write_text(path, buf.getvalue())


def plot_payoff_curve(result: TrainingResult, path: Path) -> None:
    """Mean test payoff per epoch with a +-1 std band and the NE line (paper Fig. 10/14)."""
    from sim.plotting import finish_axes, new_figure, payoff_limit, save_figure

    curves = result.curves
    cfg = result.config
    epochs = np.arange(1, curves.shape[1] + 1)
    mean, std = curves.mean(axis=0), sample_sd(curves, axis=0)
    fig = new_figure(7.0, 4.5, constrained=False)
    ax = fig.add_subplot()
    # The band is cut to the payoffs a game can end on, [0, the farthest corner].
    low, high = np.maximum(mean - std, 0.0), np.minimum(mean + std, payoff_limit())
    ax.fill_between(epochs, low, high, color="tab:red", alpha=0.2, label="+-1 std")
    ax.plot(
        epochs, mean, color="tab:red", lw=1.5, label=f"{cfg.label} invader, mean of {len(curves)}"
    )
    ne = "NE invader" if cfg.teams == "1v1" else "pairwise-NE team"
    ax.axhline(result.ne_payoff, color="k", ls="--", lw=1.2, label=f"{ne} ({result.ne_payoff:.3f})")
    ax.axhline(2.0, color="tab:green", ls=":", lw=1.0, label="territory reached (2)")
    ax.set_xlim(1, max(2, epochs[-1]))  # one epoch still spans an axis
    shape = "" if cfg.teams == "1v1" else f"{cfg.teams} team "
    title = (
        f"{shape}Test payoff vs {cfg.guard} guard ({cfg.preset} preset, {_settings(cfg)}); "
        f"final {curves[:, -1].mean():.3f} +- {sample_sd(curves[:, -1]):.3f}"
    )
    finish_axes(ax, "epoch", "payoff [units]", title, legend_size=8)
    save_figure(fig, path)


def _settings(cfg: TrainingConfig) -> str:
    """The learner's distinguishing setting for titles: FQL's defuzzification, else its name."""
    return cfg.fql.defuzz if cfg.learner == "fql" else cfg.label
