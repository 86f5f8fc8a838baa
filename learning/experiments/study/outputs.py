"""What a study leaves on disk; everything but ``study.json`` and ``cells/`` is a view of them.

Layout of a study directory::

    study.json              the normalised study: identifies it, checked before any reuse
    cells/c00012.json       one finished cell: its parameters, seeds and one row per game,
                            written atomically the moment the cell finishes (resume reads these)
    qtables/GUARD.npz       the sim-trained tables, when the study trains its own
    results.csv             THE tidy table: one row per game (TABLE_COLUMNS)
    results.parquet         the same table, when pyarrow is installed (pip install .[parquet])
    cells.csv               one summary row per cell (CELL_SUMMARY_COLUMNS)
    summary.json            per-cell and per-group summaries, failures, timing
    payoff_vs_SWEEP_AXIS.png  payoff against each swept axis, frozen vs online
    recovery_SWEEP.png      payoff per game around a traction drop, the drop marked

``results.csv`` and ``cells.csv`` hold nothing that depends on how or where the cells ran
(no wall-clock figure): the same study file gives the same bytes on either executor.
"""

from __future__ import annotations

import hashlib
import inspect
import io
import json
import math
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import bootstrap

from learning.experiments.online.outputs import games_to_level
from learning.experiments.study.cells import ROW_FIELDS
from learning.experiments.study.spec import CONFIG_KEYS, Cell, StudySpec
from sim.plotting import finish_axes, new_figure, save_figure
from sim.util import atomic
from sim.util.stats import sample_sd

MARKER = "study.json"
CELLS_DIR = "cells"
TABLES_DIR = "qtables"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
CELLS_CSV = "cells.csv"
SUMMARY = "summary.json"

TABLE_COLUMNS = (
    "study",
    "sweep",
    "cell",
    "replicate",
    "measure",
    *CONFIG_KEYS,
    *ROW_FIELDS,
)
"""Columns of the tidy table: the study, the cell (its sweep, number, replicate, measurement
and every configuration key, empty where absent or not applicable), then the game
(:data:`learning.experiments.study.cells.ROW_FIELDS`)."""

STAT_COLUMNS = ("games", "summary_games", "mean", "std", "ci_low", "ci_high", "reached")
"""Per-cell statistics: games played, games summarised (the last ``summary_last``), mean and
sample std (``ddof = 1``) of their payoff [units], its 95% bootstrap interval, games reached."""
DROP_COLUMNS = ("before_drop_mean", "after_drop_mean", "recovery_games")
"""Traction-drop cells only: mean payoff of the :data:`DROP_WINDOW` games before the drop and
after it [units], and the games after the drop until the :data:`DROP_WINDOW`-game moving
average settles within :data:`RECOVERY_TOLERANCE` of the final level (empty if it never does)."""
CELL_SUMMARY_COLUMNS = (
    "study",
    "sweep",
    "cell",
    "replicate",
    "measure",
    *CONFIG_KEYS,
    "seed",
    *STAT_COLUMNS,
    *DROP_COLUMNS,
)
DROP_WINDOW = 10
"""Games averaged just before and just after a traction drop [-]."""
RECOVERY_TOLERANCE = 0.2
"""How close the moving average must stay to the final level to count as recovered [units]."""
BOOTSTRAP_RESAMPLES = 9999
"""Resamples of each 95% bootstrap interval (percentile method, seeded per cell)."""
_MEASURE_COLOURS = {"frozen": "tab:purple", "online": "tab:red"}


# -- the cell store --------------------------------------------------------------------------


def cell_path(out: Path, index: int) -> Path:
    """Where a finished cell is stored."""
    return out / CELLS_DIR / f"c{index:05d}.json"


def store_cell(out: Path, cell: Cell, rows: list[dict[str, Any]], wall_s: float) -> None:
    """Write a finished cell's rows atomically (the commit point of the cell)."""
    record = {
        "index": cell.index,
        "digest": cell.digest(),
        "label": cell.label(),
        "seed": cell.seed,
        "drop_seed": cell.drop_seed,
        "wall_s": wall_s,
        "rows": rows,
    }
    record["sha256"] = _rows_digest(rows)
    atomic.write_json(cell_path(out, cell.index), record)


def _rows_digest(rows: list[dict[str, Any]]) -> str:
    # Over the rows' canonical JSON: an edited payoff no longer matches, and the cell reruns.
    text = json.dumps(rows, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def load_cells(out: Path, spec: StudySpec) -> dict[int, list[dict[str, Any]]]:
    """The stored rows of every finished cell of ``spec`` in ``out``.

    A file that is unreadable, does not belong to this study's cell of that number (its
    digest differs) or whose rows were changed since they were written (their sha256 differs)
    does not count as finished: the cell runs again and replaces it.
    """
    done = {}
    for cell in spec.cells:
        path = cell_path(out, cell.index)
        if not path.is_file():
            continue
        try:
            record = json.loads(path.read_text())
            rows = record["rows"]
            ok = (
                record["digest"] == cell.digest()
                and len(rows) == cell.options["games"]
                and record.get("sha256") == _rows_digest(rows)
            )
        except (OSError, ValueError, KeyError, TypeError):
            ok = False
        if ok:
            done[cell.index] = rows
    return done


def remove_stale_temp_files(out: Path) -> None:
    """Delete temp files an interrupted atomic write left in the study directory."""
    for folder in (out, out / CELLS_DIR, out / TABLES_DIR):
        if folder.is_dir():
            atomic.remove_temp_files(folder)


# -- the tidy table --------------------------------------------------------------------------


def table_rows(spec: StudySpec, done: dict[int, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """One row per game of every finished cell, in cell then game order (TABLE_COLUMNS)."""
    rows = []
    for cell in spec.cells:
        for game in done.get(cell.index, ()):
            rows.append({**_cell_columns(spec, cell), **{k: game[k] for k in ROW_FIELDS}})
    return rows


def _cell_columns(spec: StudySpec, cell: Cell) -> dict[str, Any]:
    return {
        "study": spec.name,
        "sweep": cell.sweep,
        "cell": cell.index,
        "replicate": cell.replicate,
        "measure": cell.measure,
        **cell.params,
    }


def csv_text(rows: Iterable[dict[str, Any]], columns: tuple[str, ...]) -> str:
    """Rows as CSV; floats in shortest round-trip form (exact), ``None`` as an empty field."""
    buf = io.StringIO()
    buf.write(",".join(columns) + "\n")
    for row in rows:
        buf.write(",".join(_field(row.get(c)) for c in columns) + "\n")
    return buf.getvalue()


def _field(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    return f'"{text}"' if ("," in text or '"' in text) else text


def write_parquet(path: Path, rows: list[dict[str, Any]], columns: tuple[str, ...]) -> bool:
    """Write the table as Parquet if pyarrow is installed; return whether it was written."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    table = pa.table({c: [row.get(c) for row in rows] for c in columns})
    with atomic.atomic_path(path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp)
    return True


# -- summaries -------------------------------------------------------------------------------


def interval(values: np.ndarray, seed: int) -> tuple[float, float]:
    """95% bootstrap interval of the mean (percentile method; a point for < 2 distinct values)."""
    if values.size < 2 or np.all(values == values[0]):
        m = float(values.mean()) if values.size else math.nan
        return m, m
    # scipy >= 1.15 names the generator ``rng``; older releases ``random_state``.
    key = "rng" if "rng" in inspect.signature(bootstrap).parameters else "random_state"
    res = bootstrap(
        (values,),
        np.mean,
        n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile",
        **{key: np.random.default_rng(seed)},
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def stats(payoffs: np.ndarray, outcomes: list[str], last: int, seed: int) -> dict[str, Any]:
    """:data:`STAT_COLUMNS` over the last ``last`` games (0: all)."""
    n = payoffs.size
    k = n if last == 0 else min(last, n)
    window = payoffs[n - k :]
    low, high = interval(window, seed)
    return {
        "games": int(n),
        "summary_games": int(k),
        "mean": float(window.mean()) if k else math.nan,
        "std": sample_sd(window),
        "ci_low": low,
        "ci_high": high,
        "reached": int(sum(o == "reached" for o in outcomes[n - k :])),
    }


def drop_stats(payoffs: np.ndarray, drop_game: int, final_level: float) -> dict[str, Any]:
    """:data:`DROP_COLUMNS` of a cell whose floor friction drops from game ``drop_game`` on."""
    g = drop_game - 1  # index of the first game on the new floor
    before, after = payoffs[max(0, g - DROP_WINDOW) : g], payoffs[g : g + DROP_WINDOW]
    return {
        "before_drop_mean": float(before.mean()) if before.size else math.nan,
        "after_drop_mean": float(after.mean()) if after.size else math.nan,
        "recovery_games": games_to_level(payoffs[g:], final_level, DROP_WINDOW, RECOVERY_TOLERANCE),
    }


def cell_summaries(spec: StudySpec, done: dict[int, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """One summary row per finished cell (:data:`CELL_SUMMARY_COLUMNS`)."""
    out = []
    for cell in spec.cells:
        rows = done.get(cell.index)
        if rows is None:
            continue
        payoffs = np.array([r["payoff"] for r in rows], dtype=np.float64)
        outcomes = [r["outcome"] for r in rows]
        s = stats(payoffs, outcomes, cell.options["summary_last"], cell.seed % 2**32)
        summary = {**_cell_columns(spec, cell), "seed": cell.seed, **s}
        summary.update(dict.fromkeys(DROP_COLUMNS))
        if cell.params["drop_game"]:
            summary.update(drop_stats(payoffs, cell.params["drop_game"], s["mean"]))
        out.append(summary)
    return out


def group_summaries(spec: StudySpec, done: dict[int, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Replicates pooled: one row per sweep, swept values and measurement.

    The statistics are over the summarised games (the last ``summary_last`` of each cell) of
    all replicates together; ``recovery_games`` is the mean over the replicates that recovered.
    """
    groups: dict[tuple, list[Cell]] = defaultdict(list)
    for cell in spec.cells:
        if cell.index in done:
            key = (cell.sweep, tuple(cell.params[k] for k in cell.swept), cell.measure)
            groups[key].append(cell)
    out = []
    for (sweep, values, measure), cells in groups.items():
        last = cells[0].options["summary_last"]
        payoffs, outcomes, recoveries = [], [], []
        for cell in cells:
            rows = done[cell.index]
            k = len(rows) if last == 0 else min(last, len(rows))
            payoffs.extend(r["payoff"] for r in rows[len(rows) - k :])
            outcomes.extend(r["outcome"] for r in rows[len(rows) - k :])
            if cell.params["drop_game"]:
                p = np.array([r["payoff"] for r in rows])
                level = float(p[len(p) - k :].mean())
                recoveries.append(drop_stats(p, cell.params["drop_game"], level))
        s = stats(np.array(payoffs), outcomes, 0, cells[0].seed % 2**32)
        row = {
            "sweep": sweep,
            **dict(zip(cells[0].swept, values, strict=True)),
            "measure": measure,
            "cells": len(cells),
            **s,
        }
        if recoveries:
            for name in ("before_drop_mean", "after_drop_mean"):
                row[name] = float(np.mean([r[name] for r in recoveries]))
            got = [r["recovery_games"] for r in recoveries if r["recovery_games"] is not None]
            row["recovery_games"] = float(np.mean(got)) if got else None
            row["recovered"] = f"{len(got)} of {len(recoveries)}"
        out.append(row)
    return out


def headline_lines(summary: dict[str, Any]) -> list[str]:
    """The groups of a study's summary as an aligned text table (the command's output)."""
    header = ("sweep", "values", "measure", "games", "payoff mean [95% interval]", "reached")
    table = [header]
    for g in summary["groups"]:
        skip = {"sweep", "measure", "cells", *STAT_COLUMNS, *DROP_COLUMNS, "recovered"}
        values = ", ".join(f"{k}={v}" for k, v in g.items() if k not in skip) or "-"
        stat = f"{g['mean']:.3f} [{g['ci_low']:.3f}, {g['ci_high']:.3f}]"
        if g.get("recovered"):
            rec = g["recovery_games"]
            stat += (
                f"; before drop {g['before_drop_mean']:.3f}, after {g['after_drop_mean']:.3f}, "
                f"recovered in {'-' if rec is None else f'{rec:.1f}'} games ({g['recovered']})"
            )
        table.append(
            (g["sweep"], values, g["measure"], str(g["summary_games"]), stat, str(g["reached"]))
        )
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    widths[-1] = 0  # the last column is not padded
    return [
        "  " + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        for row in table
    ]


# -- figures ---------------------------------------------------------------------------------


def write_figures(spec: StudySpec, out: Path, done: dict[int, list[dict[str, Any]]]) -> list[str]:
    """Payoff against every swept axis and the recovery curve of every drop; returns paths."""
    paths = []
    references = _references(spec, done)
    for sweep in spec.normal["sweeps"]:
        cells = [c for c in spec.cells if c.sweep == sweep["name"] and c.index in done]
        if not cells:
            continue
        for axis in sweep["axes"]:
            path = out / f"payoff_vs_{_slug(sweep['name'])}_{axis}.png"
            _plot_axis(spec, sweep, axis, cells, done, path, references)
            paths.append(str(path))
        if any(c.params["drop_game"] for c in cells):
            path = out / f"recovery_{_slug(sweep['name'])}.png"
            _plot_recovery(spec, sweep, cells, done, path)
            paths.append(str(path))
    return paths


def _references(spec: StudySpec, done) -> list[tuple[str, str, float]]:
    """``(sweep, measure, mean payoff)`` of every one-point sweep (no axes, no drop).

    Such a sweep is a reference (e.g. the kinematic model the table was trained on); the
    axis figures draw it as a horizontal line.
    """
    out = []
    for sweep in spec.normal["sweeps"]:
        cells = [c for c in spec.cells if c.sweep == sweep["name"] and c.index in done]
        if sweep["axes"] or not cells or any(c.params["drop_game"] for c in cells):
            continue
        for measure in dict.fromkeys(c.measure for c in cells):
            pooled = []
            for c in cells:
                if c.measure == measure:
                    rows = done[c.index]
                    pooled.extend(
                        r["payoff"] for r in rows[-(c.options["summary_last"] or len(rows)) :]
                    )
            out.append((sweep["name"], measure, float(np.mean(pooled))))
    return out


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name)


def _plot_axis(spec, sweep, axis: str, cells: list[Cell], done, path: Path, references) -> None:
    """Mean payoff (95% interval) against one axis; a line per measure and other-axes values."""
    values = sweep["axes"][axis]
    numeric = all(isinstance(v, (int, float)) for v in values)
    position = {repr(v): (v if numeric else i) for i, v in enumerate(values)}
    others = [a for a in sweep["axes"] if a != axis]
    lines: dict[tuple, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    last = {}
    for cell in cells:
        rows = done[cell.index]
        n = cell.options["summary_last"] or len(rows)
        key = (cell.measure, tuple(cell.params[o] for o in others))
        lines[key][repr(cell.params[axis])].extend(r["payoff"] for r in rows[-n:])
        last[cell.measure] = f"last {n} games" if cell.options["summary_last"] else f"all {n} games"
    fig = new_figure(7.0, 4.5, constrained=False)
    ax = fig.add_subplot()
    markers = "osD^v<>"
    for i, ((measure, other), by_value) in enumerate(sorted(lines.items(), key=str)):
        xs, ys, lo, hi = [], [], [], []
        for v in values:
            pooled = np.array(by_value.get(repr(v), []), dtype=np.float64)
            if pooled.size == 0:
                continue
            low, high = interval(pooled, 0)
            xs.append(position[repr(v)])
            ys.append(pooled.mean())
            lo.append(pooled.mean() - low)
            hi.append(high - pooled.mean())
        extra = ", ".join(f"{o}={v}" for o, v in zip(others, other, strict=True))
        label = f"{measure} ({last[measure]}{', ' + extra if extra else ''})"
        if not numeric:  # categories: no line between them, the series side by side
            xs = [x + 0.06 * (i - (len(lines) - 1) / 2) for x in xs]
        ax.errorbar(
            xs,
            ys,
            yerr=[lo, hi],
            marker=markers[i % len(markers)],
            ls="-" if numeric else "none",
            capsize=3,
            color=_MEASURE_COLOURS.get(measure) if not others else None,
            label=label,
        )
    if not numeric:
        ax.set_xticks(range(len(values)), [str(v) for v in values])
    for name, measure, level in references:
        ax.axhline(
            level,
            color=_MEASURE_COLOURS.get(measure, "k"),
            ls="--",
            lw=1.0,
            alpha=0.7,
            label=f"sweep {name}, {measure} ({level:.2f})",
        )
    ax.axhline(2.0, color="tab:green", ls=":", lw=1.0, label="territory reached (2)")
    unit = CONFIG_KEYS[axis].doc
    finish_axes(
        ax,
        f"{axis}: {unit}",
        "payoff [units], mean and 95% interval",
        f"{spec.name}, sweep {sweep['name']}: payoff vs {axis}",
        legend_size=8,
    )
    save_figure(fig, path)


def _plot_recovery(spec, sweep, cells: list[Cell], done, path: Path) -> None:
    """Payoff per game around the drop: replicates faint, their mean and its moving average."""
    groups: dict[tuple, list[Cell]] = defaultdict(list)
    for cell in cells:
        groups[(cell.measure, tuple(cell.params[k] for k in cell.swept))].append(cell)
    fig = new_figure(8.0, 4.8, constrained=False)
    ax = fig.add_subplot()
    drops = set()
    for (measure, values), members in sorted(groups.items(), key=str):
        colour = _MEASURE_COLOURS.get(measure) if len(groups) <= 2 else None
        curves = [np.array([r["payoff"] for r in done[c.index]]) for c in members]
        n = min(len(c) for c in curves)
        stack = np.array([c[:n] for c in curves])
        games = np.arange(1, n + 1)
        for curve in stack:
            ax.plot(games, curve, color=colour, lw=0.6, alpha=0.25)
        mean = stack.mean(axis=0)
        extra = ", ".join(f"{k}={v}" for k, v in zip(members[0].swept, values, strict=True))
        label = f"{measure}{' (' + extra + ')' if extra else ''}, {len(members)} runs"
        if n > DROP_WINDOW:  # enough games for a moving average with at least two points
            smooth = np.convolve(mean, np.ones(DROP_WINDOW) / DROP_WINDOW, mode="valid")
            ax.plot(
                games[DROP_WINDOW - 1 :],
                smooth,
                color=colour,
                lw=2.0,
                label=f"{label}: mean, {DROP_WINDOW}-game moving average",
            )
        else:  # too few games to average over: the mean itself, every game marked
            ax.plot(games, mean, "o-", color=colour, lw=2.0, ms=4, label=f"{label}: mean")
        for c in members:
            if c.params["drop_game"]:
                drops.add(
                    (c.params["drop_game"], c.params["floor_friction"], c.params["drop_friction"])
                )
    for g, before, after in sorted(drops):
        ax.axvline(
            g - 0.5,
            color="k",
            ls="--",
            lw=1.2,
            label=f"floor friction {before:g} -> {after:g} from game {g}",
        )
    ax.axhline(2.0, color="tab:green", ls=":", lw=1.0, label="territory reached (2)")
    finish_axes(
        ax,
        "game",
        "payoff [units]",
        f"{spec.name}, sweep {sweep['name']}: recovery after a traction drop",
        legend_size=8,
    )
    save_figure(fig, path)
