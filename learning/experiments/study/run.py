"""Running a study's cells on a local process pool or a Ray cluster, resumably.

:func:`run_study` checks the output directory, trains the sim-trained tables the study needs
(or loads the given one), hands every unfinished cell to an executor and stores each cell's
rows the moment it finishes (:func:`learning.experiments.study.outputs.store_cell`, atomic). An
interrupted study run again with ``resume=True`` redoes only the cells without a stored result.
Finally it writes the tidy table, the summaries and the figures from all stored cells.

Executors (the same cells, seeds and code on either, so the same result tables):

- ``process`` (default): a ``spawn`` process pool of ``workers`` processes (default: all
  cores). Each worker plays one cell at a time on one core.
- ``ray``: Ray tasks of one CPU each, on a local Ray instance started for the run
  (``workers`` CPUs, default all cores) or on the cluster at ``address``, whose nodes need
  this project installed (``pip install .[cluster]``). At most ``workers`` cells (default:
  the cluster's CPUs) are in flight at once.
- ``inline``: one cell after another in this process (tests and debugging).

Cells are handed out longest first (an online session costs more than a frozen evaluation of
the same games), so the last cells to finish are short ones and the workers finish together.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from learning.experiments.infra.executor import check_executor, executor_session, run_units
from learning.experiments.study import outputs as so
from learning.experiments.study.cells import CellTask, run_cell
from learning.experiments.study.spec import StudySpec, spec_differences
from learning.qtable import Table, load_qtable, save_qtable
from sim.util import atomic
from sim.util.validate import ConfigError, brief_differences, check_int

_KEPT = "the finished cells are stored: run the study again with --resume to continue"


@dataclass
class SweepResult:
    """A study as it stands after a run."""

    spec: StudySpec
    out: Path
    rows: list[dict[str, Any]]
    """The tidy table (:data:`learning.experiments.study.outputs.TABLE_COLUMNS`), finished cells
    only."""
    summary: dict[str, Any]
    """The contents of ``summary.json``."""
    ran: list[int] = field(default_factory=list)
    """Cells run (or attempted) by this call, in the order they finished."""
    reused: list[int] = field(default_factory=list)
    """Cells whose stored results were reused."""
    failures: dict[int, str] = field(default_factory=dict)
    """Cells that failed, with the message (cell parameters and what went wrong)."""

    @property
    def complete(self) -> bool:
        """Every cell has a stored result."""
        return self.summary["finished"] == len(self.spec.cells)


Progress = Callable[[int, int], None]
"""``progress(finished_cells, total_cells)``: on entry and after every cell."""


def run_study(
    spec: StudySpec,
    out: str | os.PathLike[str],
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    progress: Progress | None = None,
) -> SweepResult:
    """Run (or, with ``resume``, continue) the study ``spec`` into directory ``out``.

    A new study refuses a directory holding a study or any other file; ``resume`` refuses a
    directory without a study and one holding a different study (naming the differences);
    both refuse a directory another process is running a study in. All of it is checked
    before anything runs (:class:`ConfigError`). A cell that fails (a game check, a crash)
    is reported in ``failures`` and leaves no rows; the other cells go on.
    """
    out = Path(out)
    check_executor(executor, address)
    if workers is not None:
        check_int("workers", workers, 1)
    prepare_out(out, spec, resume)
    start = time.perf_counter()
    unfinished = len(spec.cells) - (len(so.load_cells(out, spec)) if out.is_dir() else 0)
    # Ray is reached before anything is written: a wrong address leaves nothing behind.
    with executor_session(executor if unfinished > 0 else "inline", workers, address):
        out.mkdir(parents=True, exist_ok=True)
        return _run(spec, out, executor, workers, progress, resume, start)


def _run(
    spec: StudySpec,
    out: Path,
    executor: str,
    workers: int | None,
    progress: Progress | None,
    resume: bool,
    start: float,
) -> SweepResult:
    with atomic.exclusive_dir(out, "a study"):
        prepare_out(out, spec, resume)  # again, now that no other run can start here
        so.remove_stale_temp_files(out)
        if not (out / so.MARKER).exists():
            atomic.write_json(out / so.MARKER, {**spec.normal, "source": spec.source})
        tables = prepare_tables(spec, out, workers)
        done = so.load_cells(out, spec)
        reused = sorted(done)
        todo = [c for c in spec.cells if c.index not in done]
        total = len(spec.cells)
        if progress is not None:
            progress(len(done), total)
        tasks = [_task(spec, c, tables) for c in sorted(todo, key=_cost, reverse=True)]
        by_index = {c.index: c for c in spec.cells}
        ran, failures = [], {}
        cells_start = time.perf_counter()
        results = run_units(run_cell, tasks, executor, workers, lost=f"; {_KEPT}")
        for _, result in results:
            ran.append(result.index)
            if result.error is None:
                so.store_cell(out, by_index[result.index], result.rows, result.wall_s)
                done[result.index] = result.rows
            else:
                failures[result.index] = result.error
            if progress is not None:
                progress(len(done), total)
        timing = {
            "executor": executor,
            "workers": workers,
            "cells_run": len(ran),
            "cells_wall_s": time.perf_counter() - cells_start if tasks else 0.0,
            "wall_s": time.perf_counter() - start,
        }
        rows, summary = write_outputs(spec, out, done, failures, timing)
    return SweepResult(spec, out, rows, summary, ran, reused, failures)


def _cost(cell) -> float:
    # Relative cost: physics games are several times dearer than kinematic ones, and an online
    # session's early exploring games run longer than a trained table's.
    per_game = 1.0 if cell.params["backend"] == "physics" else 0.2
    return cell.options["games"] * per_game * (2.0 if cell.measure == "online" else 1.0)


def _task(spec: StudySpec, cell, tables: dict[str, Table]) -> CellTask:
    needs = cell.measure == "frozen" or cell.options.get("warm_start")
    table = None
    if needs:
        guard = spec.train["guard"] if spec.train and spec.train["guard"] else cell.params["guard"]
        table = tables.get(guard) or tables.get("*")
    return CellTask(
        cell=cell,
        table=table,
        max_tilt_deg=float(spec.checks["max_tilt_deg"]),
    )


# -- the output directory --------------------------------------------------------------------


def prepare_out(out: Path, spec: StudySpec, resume: bool) -> None:
    """Raise :class:`ConfigError` unless ``out`` may receive (or continue) this study."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} exists and is not a directory")
    marker = out / so.MARKER
    if marker.is_file():
        try:
            stored = _read_json(marker)
            stored.pop("source", None)
        except ValueError:
            raise ConfigError(f"--out: {marker} is unreadable; choose another directory") from None
        if stored.get("format") != spec.normal["format"]:
            raise ConfigError(f"--out: {marker} is not a study file of this tool")
        differences = spec_differences(stored, spec.normal)
        if differences:
            shown = brief_differences(differences)
            raise ConfigError(
                f"--out: {out} holds a different study ({stored.get('name')!r}: {shown}); "
                "choose another directory"
            )
        if not resume:
            finished = len(so.load_cells(out, spec))
            raise ConfigError(
                f"--out: {out} already holds this study ({finished} of {len(spec.cells)} cells "
                "finished); continue it with --resume or choose another directory"
            )
        return
    if resume:
        raise ConfigError(f"--resume: {out} holds no study to resume (no {so.MARKER})")
    if out.is_dir() and any(out.iterdir()):
        raise ConfigError(f"--out: {out} is not empty and holds no study; choose a new directory")


def _read_json(path: Path) -> dict[str, Any]:
    """Read a JSON object (``ValueError`` if it is not one)."""
    data = json.loads(path.read_text())
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a JSON object")
    return data


# -- the sim-trained tables ------------------------------------------------------------------


def prepare_tables(spec: StudySpec, out: Path, workers: int | None) -> dict[str, Table]:
    """The tables the cells play: ``{guard: table}``, or ``{"*": table}`` for a given file.

    With ``train`` each guard's table is trained on the kinematic model (paper Algorithm 2,
    :func:`learning.train.run.run_training`) and cached in ``qtables/GUARD.npz``; with
    several runs the median run's table is kept
    (:attr:`learning.train.config.TrainingResult.median_run`).
    """
    if not spec.needs_table:
        return {}
    if spec.qtable_path is not None:
        from learning.experiments.infra.checkpoint import file_sha256

        if file_sha256(spec.qtable_path) != spec.normal["qtable"]["sha256"]:
            raise ConfigError(f"qtable: {spec.qtable_path} changed since the study was read")
        return {"*": load_qtable(spec.qtable_path)}
    return {g: _trained(spec, out, g, workers) for g in spec.table_guards()}


def _trained(spec: StudySpec, out: Path, guard: str, workers: int | None) -> Table:
    from learning.presets import preset
    from learning.train.run import run_training

    train = spec.train or {}
    path = out / so.TABLES_DIR / f"{guard}.npz"
    wanted = {**train, "guard": guard}
    if path.is_file():
        with contextlib.suppress(ConfigError):
            table = load_qtable(path)
            if table.meta.get("train") == wanted:
                return table
    config = preset(
        train["preset"], guard=guard, runs=train["runs"], epochs=train["epochs"], seed=train["seed"]
    )
    result = run_training(config, workers=workers)
    best = result.median_run  # the representative table, as the sim-to-real tests use
    table = result.median_table(
        {
            "trained_by": "territory study",
            "train": wanted,
            "training": config.to_dict(),
            "run": best,
            "final_test_payoff": float(result.final_payoffs[best]),
        }
    )
    save_qtable(path, table)
    return table


# -- outputs ---------------------------------------------------------------------------------


def write_outputs(
    spec: StudySpec,
    out: Path,
    done: dict[int, list[dict[str, Any]]],
    failures: dict[int, str],
    timing: dict[str, Any],
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Write the tidy table, the summaries and the figures from the stored cells."""
    rows = so.table_rows(spec, done)
    atomic.write_text(out / so.RESULTS_CSV, so.csv_text(rows, so.TABLE_COLUMNS))
    files = {"study": str(out / so.MARKER), "results": str(out / so.RESULTS_CSV)}
    parquet = out / so.RESULTS_PARQUET
    if so.write_parquet(parquet, rows, so.TABLE_COLUMNS):
        files["results_parquet"] = str(parquet)
    cells = so.cell_summaries(spec, done)
    atomic.write_text(out / so.CELLS_CSV, so.csv_text(cells, so.CELL_SUMMARY_COLUMNS))
    files["cells"] = str(out / so.CELLS_CSV)
    files["figures"] = so.write_figures(spec, out, done)
    labels = {c.index: c.label() for c in spec.cells}
    summary = {
        "study": spec.name,
        "description": spec.normal["description"],
        "source": spec.source,
        "cells": len(spec.cells),
        "finished": len(done),
        "failed": len(failures),
        "complete": len(done) == len(spec.cells),
        "games": len(rows),
        "groups": so.group_summaries(spec, done),
        "cell_summaries": cells,
        "failures": [
            {"cell": i, "label": labels[i], "error": failures[i]} for i in sorted(failures)
        ],
        "timing": timing,
        "files": {**files, "summary": str(out / so.SUMMARY)},
    }
    atomic.write_json(out / so.SUMMARY, summary)
    return rows, summary
