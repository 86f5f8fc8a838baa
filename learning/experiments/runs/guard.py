"""``territory train --learn guard|both`` as an experiment: runs, benchmarks, exploitability.

:func:`train_guards` runs a :class:`learning.train.guard.GuardTrainingConfig`, writes each
run's final tables (``guard-NN.npz``, and ``invader-NN.npz`` when both sides learn),
the learning curves (``test_payoffs.csv``, ``learning_curves.png``), run 00's guard's payoff
over the invader's start beside ``optimal-r``'s (``payoff_map.png``) and ``summary.json``, and
returns the summary:

- the final test payoffs with their mean and 95 % interval, beside the fixed guards' payoffs
  against the same invader (the optimal guard is the benchmark; the guard maximises);
- with both sides learning, each frozen side against the analytic opponent (the guard against
  the NE invader, the invader against the optimal guard) and the **exploitability** of each
  side and NashConv on the judging start sets, over response sets that hold the co-learned
  opponent, every analytic strategy and trained best responses
  (:mod:`learning.experiments.judge.exploitability`).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra import outdir
from learning.experiments.infra.outdir import claim
from learning.experiments.judge.exploitability import (
    JUDGE_SETS,
    exploitability,
    exploitability_curve,
)
from learning.experiments.judge.guards import PRIOR_GUARD, plot_guard_payoff_map
from learning.qtable import save_qtable
from learning.train.config import TrainingConfig
from learning.train.guard import (
    GuardSimulation,
    GuardTrainingConfig,
    fixed_payoff,
    guard_payoffs,
    run_guard_simulations,
)
from learning.train.invader import greedy_payoffs
from sim.core.policies import Pose
from sim.core.rules import OUTCOME_NAMES
from sim.util import atomic
from sim.util.stats import mean_interval
from sim.util.validate import ConfigError

MARKER = outdir.GUARD_TRAINING
"""The marker of a guard training run."""
PRIOR = {
    "facl": "zero actor = the irrational guard (chases the invader)",
    "fql": "zero table = random relative headings (ties broken at random)",
}
"""What a fresh guard does before it learns (relative frame), said beside every result."""


def prior(learner: str, frame: str) -> str:
    """What a fresh guard of ``learner`` does before it learns, in ``frame``."""
    if frame == "relative":
        return PRIOR[learner]
    if frame == "radius-aware":
        if learner == "facl":
            return "zero actor = the optimal-r guard (heads for M*): an analytic prior"
        return "zero table = random headings relative to the bearing to M* (ties at random)"
    if learner == "facl":
        return "zero actor = global heading 0 (global frame: not the irrational guard)"
    return "zero table = random global headings (ties broken at random)"


def summarise(
    config: GuardTrainingConfig,
    sims: list[GuardSimulation],
    br_seeds: int = 0,
    workers: int = 1,
    judge: Sequence[str] = JUDGE_SETS,
    games: int | None = None,
) -> dict[str, Any]:
    """The headline numbers of a guard training run (``summary.json`` without file names).

    ``games`` keeps the first ``games`` starts of each judging set (default: all).
    """
    final = np.array([s.test_payoffs[-1] for s in sims])
    ti, tg = config.test_invader, config.test_guard
    invader = "ne" if config.learn == "both" else config.invader
    fixed = {g: fixed_payoff(invader, g, ti, tg) for g in ("optimal", "optimal-r", "irrational")}
    stat = mean_interval(final)
    summary: dict[str, Any] = {
        "learn": config.learn,
        "learner": config.learner,
        "invader": config.invader if config.learn == "guard" else "learning",
        "frame": config.frame,
        "preset": config.preset,
        "region": "arena" if config.region.anywhere else "paper",
        "runs": config.runs,
        "epochs": config.epochs,
        "seed": config.seed,
        "prior": prior(config.learner, config.frame),
        "final_payoffs": [float(v) for v in final],
        "final_outcomes": [OUTCOME_NAMES[s.test_outcomes[-1]] for s in sims],
        "mean": stat["mean"],
        "interval": stat,
        "fixed_guards": fixed,
        "optimal_payoff": fixed["optimal"],
        "runs_above_optimal": int(np.sum(final > fixed["optimal"])),
        "control_steps": int(sum(s.steps for s in sims)),
    }
    if config.learn == "both":
        start = [(Pose(*ti, 0.0), Pose(*tg, 0.0))]
        rng = np.random.default_rng(0)
        vs_ne = [guard_payoffs(config, s.guard, "ne", start, rng)[0] for s in sims]
        icfg = TrainingConfig(
            guard="optimal", learner=config.learner, fql=config.invader_fql,
            facl=config.invader_facl,
        )  # fmt: skip
        vs_opt = [greedy_payoffs(icfg, s.invader, start, rng)[0] for s in sims]
        summary["co_learned"] = {"mean": stat["mean"], "half_width": stat["half_width"]}
        summary["frozen_vs_analytic"] = {
            "guard_vs_ne_invader": mean_interval(vs_ne),
            "invader_vs_optimal_guard": mean_interval(vs_opt),
            "ne_vs_optimal": fixed_payoff("ne", "optimal", ti, tg),
        }
        if br_seeds > 0 and judge:
            summary["exploitability"] = exploitability(
                config, sims, br_seeds, judge, workers, games
            )
        if sims[0].snapshots and judge:
            summary["co_learning_curve"] = exploitability_curve(config, sims, judge, workers, games)
    return summary


def train_guards(
    config: GuardTrainingConfig,
    out: str | Path,
    workers: int = 1,
    force: bool = False,
    br_seeds: int = 0,
    judge: Sequence[str] = JUDGE_SETS,
    games: int | None = None,
    curve_points: int = 0,
    map_cells: int = 20,
) -> dict[str, Any]:
    """Run ``config``, write its tables, curves and summary to ``out``; return the summary.

    With both sides learning, ``curve_points`` > 0 judges the pair at that many evenly spaced
    epochs besides the start (``co_learning_curve``, ``exploitability_curve.png``);
    ``map_cells``: cells a side of ``payoff_map.png``.
    """
    out = Path(out)
    claim(out, MARKER)
    if not force and (out / MARKER).is_file():
        raise ConfigError(
            f"--out: {out} already holds a training run; choose another directory or pass --force"
        )
    sims = run_guard_simulations(config, workers, snapshots=curve_points)
    summary = summarise(config, sims, br_seeds, workers, judge, games)
    meta = {"config": config.to_dict(), "kind": "guard-training"}
    files: dict[str, str] = {}
    with atomic.staged_dir(out) as stage:
        for s in sims:
            run_meta = {**meta, "run": s.index, "epochs": config.epochs}
            save_qtable(stage / f"guard-{s.index:02d}.npz", config.guard_table(s.guard, run_meta))
            if s.invader is not None:
                table = config.invader_table(s.invader, run_meta)
                save_qtable(stage / f"invader-{s.index:02d}.npz", table)
        buf = io.StringIO()
        buf.write("epoch," + ",".join(f"run_{s.index:02d}" for s in sims) + "\n")
        for j in range(config.epochs):
            buf.write(f"{j}," + ",".join(f"{s.test_payoffs[j]:.17g}" for s in sims) + "\n")
        atomic.write_text(stage / "test_payoffs.csv", buf.getvalue())
        plot_guard_curves(stage / "learning_curves.png", config, sims, summary)
        versus = config.invader if config.learn == "guard" else "ne"
        plot_guard_payoff_map(
            config.guard_table(sims[0].guard, meta), versus, stage / "payoff_map.png",
            title=f"{config.label} guard ({config.preset}, run 00) vs the {versus} invader: "
            f"payoff over the invader's start beside {PRIOR_GUARD}'s",
            cells=map_cells, workers=workers,
        )  # fmt: skip
        files = {
            "curves": str(out / "test_payoffs.csv"),
            "figure": str(out / "learning_curves.png"),
            "payoff_map": str(out / "payoff_map.png"),
            **_curve_figure(stage, out, summary),
            "guard_tables": [str(out / f"guard-{s.index:02d}.npz") for s in sims],
            "summary": str(out / "summary.json"),
        }
        if "exploitability" in summary:
            # The frozen pairs as files: anyone can replay the exploitability with the league.
            summary["exploitability"]["runs"] = [
                {
                    "invader_table": str(out / f"invader-{s.index:02d}.npz"),
                    "guard_table": str(out / f"guard-{s.index:02d}.npz"),
                }
                for s in sims
            ]
        summary["files"] = files
        atomic.write_json(stage / MARKER, {"kind": "guard-training", "config": config.to_dict()})
        atomic.write_json(stage / "summary.json", summary)
    return summary


def plot_guard_curves(
    path: Path, config: GuardTrainingConfig, sims: list[GuardSimulation], summary: dict[str, Any]
) -> None:
    """The test payoff after every epoch: each run thin, the mean bold, the benchmarks as lines.

    With both sides learning the test game is played by both learners, so the one curve is
    both sides' learning curve: the guard pushes it up, the invader down; the frozen sides
    against their analytic opponents are marked at the last epoch.
    """
    from sim.plotting import finish_axes, new_figure, save_figure

    curves = np.array([s.test_payoffs for s in sims])
    epochs = np.arange(1, config.epochs + 1)
    fig = new_figure(7.0, 4.2, constrained=False)
    ax = fig.add_subplot()
    for row in curves:
        ax.plot(epochs, row, color="0.75", lw=0.6)
    ax.plot(epochs, curves.mean(axis=0), color="C3", lw=1.8, label=f"mean of {len(sims)} runs")
    fixed = summary["fixed_guards"]
    ax.axhline(
        fixed["optimal"], color="C0", ls="--", lw=1, label=f"optimal guard {fixed['optimal']:.3f}"
    )
    ax.axhline(
        fixed["optimal-r"], color="C2", ls=":", lw=1, label=f"optimal-r {fixed['optimal-r']:.3f}"
    )
    if config.learn == "both":
        frozen = summary["frozen_vs_analytic"]
        g, i = frozen["guard_vs_ne_invader"]["mean"], frozen["invader_vs_optimal_guard"]["mean"]
        ax.plot([epochs[-1]], [g], "^", color="C0", label=f"frozen guard vs NE invader {g:.3f}")
        ax.plot(
            [epochs[-1]], [i], "v", color="C3", label=f"frozen invader vs optimal guard {i:.3f}"
        )
        who = "both sides learning: the guard raises the payoff, the invader lowers it"
    else:
        who = f"{config.label} guard learning against the {config.invader} invader (it maximises)"
    finish_axes(ax, "epoch", "test payoff [units]", who)
    save_figure(fig, path)


def _curve_figure(stage: Path, out: Path, summary: dict[str, Any]) -> dict[str, str]:
    """Draw ``exploitability_curve.png`` if the summary holds the co-learning curve."""
    if "co_learning_curve" not in summary:
        return {}
    curve, final = summary["co_learning_curve"], summary.get("exploitability")
    plot_exploitability_curve(stage / "exploitability_curve.png", curve, final)
    return {"exploitability_curve": str(out / "exploitability_curve.png")}


def plot_exploitability_curve(
    path: Path, curve: dict[str, Any], final: dict[str, Any] | None = None
) -> None:
    """The pair's exploitability over training, one panel per start set.

    Lines: each side's gain and NashConv against the analytic responses (mean over runs, the
    95 % band for NashConv); markers at the last epoch: the same with trained best responses
    added (``final``, the reported exploitability), which is never below the line.
    """
    from sim.plotting import finish_axes, new_figure, save_figure

    names = [k for k in curve if isinstance(curve[k], dict)]
    epochs = np.asarray(curve["epochs"])
    fig = new_figure(4.6 * len(names) + 0.6, 4.8)
    axes = fig.subplots(1, len(names), squeeze=False)[0]
    styles = {"nash_conv": ("C3", "NashConv"), "guard": ("C0", "of the guard"),
              "invader": ("C2", "of the invader")}  # fmt: skip
    for ax, name in zip(axes, names, strict=True):
        rec = curve[name]
        for side, (colour, label) in styles.items():
            mean = np.asarray(rec[side]["mean"])
            lw = 1.8 if side == "nash_conv" else 1.0
            ax.plot(epochs, mean, color=colour, lw=lw, marker=".", label=f"{label}, analytic")
            if side == "nash_conv" and None not in rec[side]["half_width"]:
                hw = np.asarray(rec[side]["half_width"], dtype=float)
                ax.fill_between(epochs, mean - hw, mean + hw, color=colour, alpha=0.15, lw=0)
            if final is not None and name in final:
                ax.plot(
                    [epochs[-1]], [final[name][side]["mean"]], marker="*", ms=11, color=colour,
                    ls="none", label=f"{label}, with trained responses",
                )  # fmt: skip
        n, runs = rec["n_starts"], len(rec["nash_conv"]["per_run"])
        title = f"{name} ({n} start{'s' if n != 1 else ''}), mean of {runs} runs"
        finish_axes(ax, "epoch", "exploitability [units]", title)
    save_figure(fig, path)
