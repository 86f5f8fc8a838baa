"""Sim-to-real over every table of a training (paper 7.1), on the model and on the robots.

Each kinematic-trained Q-table is played greedily on the model it was trained on and on the
physics robots.

The paper tested one table on its lab robots; a table is one draw of a training run, so here
every table of both trainings is tested, on every :data:`SETUPS` entry, for the same number of
games each, and the gap (robots minus model) is summarised over the tables. The NE invader is
played on the same setups as the benchmark.

Each evaluation is one :class:`Unit`: picklable, with its own seed, so the units can be shared
out over worker processes (:mod:`learning.train.pool`) in any order and give the same
numbers. The physics setups of one table use the same seed, so their games see the same start
jitter and tracker noise draws (paired comparisons).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.judge.evaluate import evaluate_table, write_evaluation
from learning.experiments.paper.claims import WITHIN
from learning.qtable import load_qtable
from sim.physics.params import MUJOCO_WHEEL_SEPARATION
from sim.registry import jittered_model
from sim.util import atomic
from sim.util.stats import mean_interval

SETUPS: dict[str, dict[str, Any]] = {
    "kinematic": {},
    "kinematic-jitter": {},
    "physics": {"robot_contact": "pass"},
    "physics-uncalibrated": {"robot_contact": "pass", "wheel_separation": 1.0},
    "physics-touch": {"robot_contact": "capture"},
    "physics-mujoco": {
        "robot_contact": "pass",
        "engine": "mujoco",
        "wheel_separation": MUJOCO_WHEEL_SEPARATION,
    },
}
"""Where a table is tested: the ideal model it was trained on, from the exact starts; the model
with the robots' start placement error (the same draws as the robots' games: like for like);
the robots under the referee's centre-distance rule (the default), calibrated drive; the same
with the uncalibrated drive (``s = 1``); the robots under the touch rule (a chassis contact is
capture); the same robots in MuJoCo, its own calibrated drive (sim-to-sim: the same draws as
the PyBullet robots' games, game for game)."""
MODEL_SETUPS = ("kinematic", "kinematic-jitter")
PHYSICS_SETUPS = tuple(name for name in SETUPS if name not in MODEL_SETUPS)
REFERENCE = "kinematic-jitter"
"""The model setup each physics setup's gap is taken against: the same start jitter, so the
gap is the physics alone (the gap to the exact-start model is reported beside it)."""


@dataclass(frozen=True)
class Unit:
    """One evaluation: a table (or the NE invader) vs a guard on a setup, ``games`` games."""

    guard: str
    setup: str
    games: int
    seed: tuple[int, ...]
    """Entropy and spawn key of its root ``SeedSequence``."""
    table: str | None = None
    """Path of the Q-table; ``None`` plays the NE invader."""
    run: int | None = None
    """The training run the table comes from."""
    out: str | None = None
    """Directory to write its games and figure to (the representative tables only)."""

    @property
    def key(self) -> str:
        who = "ne" if self.table is None else f"run-{self.run:02d}"
        return f"{self.guard}-{who}-{self.setup}"

    def params(self):
        """The physics parameters of its setup (``None`` on the kinematic model)."""
        if self.setup in MODEL_SETUPS:
            return None
        from sim.physics import PhysicsParams

        return PhysicsParams(**SETUPS[self.setup])


def evaluate_unit(unit: Unit) -> dict[str, Any]:
    """Play one unit; its summary (an evaluation's summary and the unit)."""
    invader = "ne" if unit.table is None else load_qtable(unit.table)
    backend = "kinematic" if unit.setup in MODEL_SETUPS else "physics"
    entropy, *key = unit.seed
    seed = np.random.SeedSequence(entropy, spawn_key=tuple(key))
    world = jittered_model if unit.setup == "kinematic-jitter" else None
    evaluation = evaluate_table(
        invader, unit.guard, backend, unit.games, seed, unit.params(), world=world
    )
    if unit.out is not None:
        who = "NE invader" if unit.table is None else f"table of run {unit.run}"
        title = f"{who} vs {unit.guard} guard, {unit.setup}"
        summary = write_evaluation(evaluation, Path(unit.out), title=title)
    else:
        summary = evaluation.summary()
    return {**summary, "unit": asdict(unit)}


def units(
    tables: dict[str, list[str]],
    median: dict[str, int],
    games: int,
    seed: int,
    out: Path | None = None,
    setups: Iterable[str] = tuple(SETUPS),
) -> list[Unit]:
    """Every table of each guard on every setup, and the NE invader on every setup.

    ``tables[guard]`` lists the table files of a training in run order; ``median[guard]``
    names the representative run, whose games (and the NE invader's) are written to
    ``out/SETUP-GUARD/`` and ``out/ne-SETUP-GUARD/``.
    """
    found = []
    for g, (guard, paths) in enumerate(tables.items()):
        for setup in setups:
            ne_out = None if out is None else str(out / f"ne-{setup}-{guard}")
            found.append(Unit(guard, setup, games, (seed, g, len(paths)), None, None, ne_out))
            for run, path in enumerate(paths):
                keep = out is not None and run == median[guard]
                where = str(out / f"{setup}-{guard}") if keep else None
                found.append(Unit(guard, setup, games, (seed, g, run), path, run, where))
    return found


def cached(out: Path, unit: Unit) -> dict[str, Any] | None:
    """The stored result of ``unit`` in ``out/units/``, if it was made with the same settings."""
    path = out / "units" / f"{unit.key}.json"
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(stored, dict) or stored.get("unit") != json.loads(json.dumps(asdict(unit))):
        return None
    if stored.get("std", 0.0) is None:
        # One game has no spread: JSON holds null, the figures NaN (as a fresh run's do).
        stored["std"] = math.nan
    return stored


def store(out: Path, result: dict[str, Any]) -> None:
    """Keep one unit's result (atomically) for a rerun to reuse."""
    unit = Unit(**{**result["unit"], "seed": tuple(result["unit"]["seed"])})
    atomic.write_json(out / "units" / f"{unit.key}.json", result)


def summarise(results: Iterable[dict[str, Any]], median: dict[str, int]) -> dict[str, Any]:
    """Per guard and setup: every table's level, the gaps to the model, reach figures.

    ``gap`` is over the tables: a physics setup's mean payoff minus the model's with the
    same start jitter (:data:`REFERENCE`), with its 95 % interval (``gap_to`` names the
    setup; ``gap_exact_start``: the same against the exact-start model); the jittered model's
    own gap is to the exact-start model (what the jitter alone costs). ``within`` counts tables
    whose gap is within :data:`WITHIN`. Against the irrational guard ``reach_kept`` is the
    share of games reached on a setup by the tables that reach on the (exact-start) model.
    """
    by: dict[tuple[str, str], dict[int, dict[str, Any]]] = {}
    ne: dict[str, dict[str, Any]] = {}
    for r in results:
        u = r["unit"]
        if u["run"] is None:
            ne.setdefault(u["guard"], {})[u["setup"]] = _brief(r)
        else:
            by.setdefault((u["guard"], u["setup"]), {})[u["run"]] = r
    out: dict[str, Any] = {"ne": ne, "median_run": median, "guards": {}}
    for guard in dict.fromkeys(g for g, _ in by):
        model = by.get((guard, "kinematic"), {})
        jittered = by.get((guard, REFERENCE), {})
        reaching = [run for run, r in model.items() if r["reached"] == r["games"]]
        setups: dict[str, Any] = {}
        for (g, setup), runs in by.items():
            if g != guard:
                continue
            tables = [{"run": run, **_brief(runs[run])} for run in sorted(runs)]
            entry: dict[str, Any] = {
                "tables": tables,
                "level": mean_interval(t["mean"] for t in tables),
                "median_table": _brief(runs[median[guard]]) if median[guard] in runs else None,
                "reached": int(sum(t["reached"] for t in tables)),
                "games": int(sum(t["games"] for t in tables)),
            }
            base, base_name = model, "kinematic"
            if setup in PHYSICS_SETUPS and jittered:
                base, base_name = jittered, REFERENCE
            if setup != "kinematic" and base:
                gaps = [runs[run]["mean"] - base[run]["mean"] for run in sorted(runs)]
                entry["gaps"] = gaps
                entry["gap"] = mean_interval(gaps)
                entry["gap_to"] = base_name
                if base is not model and model:
                    exact = [runs[run]["mean"] - model[run]["mean"] for run in sorted(runs)]
                    entry["gap_exact_start"] = mean_interval(exact)
                entry["within"] = int(sum(abs(d) <= WITHIN for d in gaps))
                kept = [runs[run] for run in reaching if run in runs]
                entry["reaching_tables"] = len(kept)
                played = sum(r["games"] for r in kept)
                entry["reach_kept"] = (
                    sum(r["reached"] for r in kept) / played if played else math.nan
                )
            setups[setup] = entry
        out["guards"][guard] = setups
    return out


def _brief(summary: dict[str, Any]) -> dict[str, Any]:
    return {
        "mean": summary["mean"],
        "std": summary["std"],
        "reached": summary["reached"],
        "games": summary["games"],
        "payoffs": [float(v) for v in summary["payoffs"]],
        "outcomes": sorted(set(summary["outcomes"])),
    }


TABLE_COLUMNS = ("guard", "run", "setup", "mean", "std", "reached", "games", "gap")
"""Columns of ``tables.csv``: one row per table and setup (the NE invader as run ``ne``)."""


def tables_csv_text(summary: dict[str, Any]) -> str:
    """Every table on every setup, and the NE invader, as CSV (:data:`TABLE_COLUMNS`)."""
    lines = [",".join(TABLE_COLUMNS)]
    for guard, setups in summary["guards"].items():
        for setup, entry in setups.items():
            gaps = entry.get("gaps")
            for i, t in enumerate(entry["tables"]):
                gap = "" if gaps is None else repr(gaps[i])
                lines.append(
                    f"{guard},{t['run']},{setup},{t['mean']!r},{t['std']!r},"
                    f"{t['reached']},{t['games']},{gap}"
                )
    for guard, setups in summary["ne"].items():
        for setup, t in setups.items():
            lines.append(
                f"{guard},ne,{setup},{t['mean']!r},{t['std']!r},{t['reached']},{t['games']},"
            )
    return "\n".join(lines) + "\n"


def plot_gaps(path: Path, summary: dict[str, Any]) -> None:
    """Per table: its physics payoff against its kinematic one, every physics setup."""
    from sim.plotting import finish_axes, new_figure, save_figure

    guards = list(summary["guards"])
    fig = new_figure(5.0 * len(guards), 4.6)
    markers = {"physics": "o", "physics-uncalibrated": "s", "physics-touch": "^"}
    for i, guard in enumerate(guards, start=1):
        ax = fig.add_subplot(1, len(guards), i)
        setups = summary["guards"][guard]
        reference = REFERENCE if REFERENCE in setups else "kinematic"
        model = [t["mean"] for t in setups[reference]["tables"]]
        for setup, marker in markers.items():
            if setup not in setups:
                continue
            entry = setups[setup]
            values = [t["mean"] for t in entry["tables"]]
            gap = entry["gap"]
            ax.plot(
                model,
                values,
                marker,
                ms=6,
                alpha=0.8,
                label=f"{setup}: gap {gap['mean']:+.2f} +- {gap['half_width'] or 0:.2f}",
            )
        low = min(model + [t["mean"] for s in setups.values() for t in s["tables"]]) - 0.2
        high = max(model + [t["mean"] for s in setups.values() for t in s["tables"]]) + 0.2
        ax.plot([low, high], [low, high], "k-", lw=0.8, label="robots = model")
        ax.set_xlim(low, high)
        ax.set_ylim(low, high)
        finish_axes(
            ax,
            f"model ({reference}): payoff [units]",
            "robots: mean payoff [units]",
            f"vs the {guard} guard: each table, model vs robots",
            fontsize=9,
            rim=True,
        )
    save_figure(fig, path)


__all__ = [
    "MODEL_SETUPS",
    "PHYSICS_SETUPS",
    "REFERENCE",
    "SETUPS",
    "Unit",
    "cached",
    "evaluate_unit",
    "plot_gaps",
    "store",
    "summarise",
    "tables_csv_text",
    "units",
]
