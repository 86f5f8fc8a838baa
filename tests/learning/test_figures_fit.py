"""Every kind of figure the toolkit writes keeps its text inside the frame and its legend off
the data.

Each test makes one kind of figure the way the toolkit does (the command line at tiny budgets,
or the plotting function on small made-up inputs); ``Figure.savefig`` is wrapped so that each
saved figure is checked as it is written.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text

from learning.experiments.paper import reproduce, sim_to_real
from learning.experiments.study.run import run_study
from learning.experiments.study.spec import load_study

TOLERANCE = 1.0
"""Slack for the rounding of text extents [px]."""


def problems(fig: Figure, cropped: bool = False) -> list[str]:
    """What sticks out of ``fig``'s frame, or lies on an axes' data area, one line each.

    ``cropped``: saved with ``bbox_inches="tight"``, so the frame is what is drawn.
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    frame = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans) if cropped else fig.bbox
    found = []

    def outside(bbox) -> bool:
        return (
            bbox.x0 < frame.x0 - TOLERANCE
            or bbox.y0 < frame.y0 - TOLERANCE
            or bbox.x1 > frame.x1 + TOLERANCE
            or bbox.y1 > frame.y1 + TOLERANCE
        )

    texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):  # only the ticks that are drawn
            ticks = axis.get_tightbbox(renderer)
            if ticks is not None and outside(ticks):
                found.append(f"{axis.__class__.__name__} of {ax.get_title()!r} leaves the frame")
        tick_labels = {id(t) for t in ax.get_xticklabels() + ax.get_yticklabels()}
        texts = [t for t in texts if id(t) not in tick_labels]
        legend = ax.get_legend()
        if legend is not None and legend.get_window_extent(renderer).overlaps(ax.bbox):
            found.append(f"the legend of {ax.get_title()!r} lies on the data")
    for t in texts:
        if outside(t.get_window_extent(renderer)):
            found.append(f"text {t.get_text()!r} leaves the frame")
    return found


@pytest.fixture
def saved(monkeypatch):
    """``{file name: problems}`` of every figure saved while the test runs."""
    checked: dict[str, list[str]] = {}
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        name = Path(str(fname)).name  # save_figure writes ".NAME.png.RANDOM.png", then renames
        checked[name[1:].split(".png")[0] + ".png" if name.startswith(".") else name] = problems(
            self, kwargs.get("bbox_inches") == "tight"
        )
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return checked


def assert_fit(saved: dict[str, list[str]], expected: int) -> None:
    assert len(saved) >= expected, sorted(saved)
    bad = {name: p for name, p in saved.items() if p}
    assert not bad, bad


def test_the_checker_sees_a_clipped_label_and_a_legend_on_the_data():
    fig = Figure(figsize=(7.0, 4.5))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.0, top=0.90)  # no room for the label
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="a line")
    ax.set_xlabel("game")
    ax.set_title("a title far too long to fit in a figure seven inches wide " * 2)
    ax.legend()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    found = problems(fig)
    assert any("'game'" in p for p in found)
    assert any("title far too long" in p for p in found)
    assert any("legend" in p for p in found)


def test_play_train_evaluate_and_online_figures_fit(run_cli, tmp_path, saved):
    play = ["play", "--out", tmp_path / "play", "--json"]
    assert run_cli(play)[0] == 0
    train = ["train", "--guard", "optimal", "--runs", "2", "--epochs", "3", "--json"]
    assert run_cli([*train, "--out", tmp_path / "train"])[0] == 0
    table = tmp_path / "train" / "run-00" / "qtable.npz"
    evaluate = ["evaluate", "--qtable", table, "--guard", "optimal", "--games", "2", "--json"]
    assert run_cli([*evaluate, "--out", tmp_path / "evaluate"])[0] == 0
    online = ["online", "--guard", "optimal", "--games", "3", "--json"]
    assert run_cli([*online, "--out", tmp_path / "online"])[0] == 0
    assert run_cli([*online, "--replicates", "2", "--out", tmp_path / "replicates"])[0] == 0
    names = set(saved)
    assert {"trajectory.png", "payoff_curve.png", "trajectories.png"} <= names
    assert {"payoff_per_game.png", "last_game.png", "final_test_epoch.png"} <= names
    assert_fit(saved, 6)


STUDY = (
    (Path(__file__).parent / "experiments" / "tiny_study.toml")
    .read_text()
    .replace(
        'name = "tiny"',
        'name = "a study whose name is long enough to make the title of its figures wrap"',
    )
)


def test_study_figures_fit(tmp_path, saved):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    result = run_study(load_study(path), tmp_path / "out", executor="inline")
    assert result.complete
    assert any(name.startswith("payoff_vs_") for name in saved)
    assert_fit(saved, 1)


DROP = """\
name = "drop"
seed = 1
train = { epochs = 5 }

[base]
backend = "physics"
time_limit = 3

[measure]
frozen = { games = 3 }
online = { games = 3 }

[[sweep]]
name = "drop"
set = { floor_friction = 1.0, drop_game = 2, drop_friction = 0.3 }
"""


@pytest.mark.slow
def test_recovery_figure_fits_and_labels_only_what_it_draws(tmp_path, saved):
    path = tmp_path / "study.toml"
    path.write_text(DROP)
    result = run_study(load_study(path), tmp_path / "out", executor="inline")
    assert result.complete and "recovery_drop.png" in saved
    assert_fit(saved, 1)


def test_the_replicate_band_is_a_range_for_two_and_stays_in_the_payoff_range():
    from learning.experiments.online.replicates import draw_replicates
    from sim.plotting import new_figure, payoff_limit

    assert payoff_limit() == pytest.approx(np.hypot(20.0, 15.0))  # (0, 0) from (20, 15)
    fig = new_figure(7.0, 4.5)
    ax = fig.add_subplot()
    a, b = np.array([3.0, 20.0, 5.0]), np.array([5.0, 2.0, 6.0])
    draw_replicates(ax, [a, b], "tab:red", "FQL")
    (band,) = ax.collections
    (path,) = band.get_paths()
    ys = path.vertices[:, 1]
    assert ys.max() == pytest.approx(20.0) and ys.min() == pytest.approx(2.0)  # min to max
    assert "range" in ax.get_legend_handles_labels()[1][0]
    ax.clear()
    draw_replicates(ax, [a, b, np.array([40.0, 1.0, 9.0])], "tab:red", "FQL")
    ys = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert ys.max() <= payoff_limit() and ys.min() >= 0.0  # a t interval, cut


def _gaps_summary() -> dict:
    def entry(values):
        tables = [
            {"mean": v, "std": 0.1, "reached": 0, "games": 2, "run": i}
            for i, v in enumerate(values)
        ]
        return {"tables": tables, "gap": {"mean": 0.12, "half_width": 0.04}}

    model = [4.1, 4.3, 4.6, 4.9]
    guards = {}
    for guard in ("optimal", "irrational"):
        guards[guard] = {
            "kinematic": entry(model),
            "physics": entry([v + 0.1 for v in model]),
            "physics-uncalibrated": entry([v + 0.3 for v in model]),
            "physics-touch": entry([v + 1.2 for v in model]),
        }
    return {"guards": guards}


def _sessions(root: Path, name: str, n: int, games: int, rng: np.random.Generator) -> list[str]:
    dirs = []
    for k in range(n):
        d = root / name / f"session-{k:02d}"
        d.mkdir(parents=True)
        with open(d / "games.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["game", "payoff"])
            for g in range(games):
                w.writerow([g + 1, 4.0 + rng.exponential(2.0)])
        dirs.append(str(d))
    return dirs


def test_sim_to_real_and_reproduce_figures_fit(tmp_path, saved):
    sim_to_real.plot_gaps(tmp_path / "gaps.png", _gaps_summary())
    rng = np.random.default_rng(0)
    online = {}
    for prefix in ("model", "robots", "touch", "finetune", "improved-robots"):
        for guard in ("optimal", "irrational"):
            online[f"{prefix}-{guard}"] = {
                "sessions_dirs": _sessions(tmp_path, f"{prefix}-{guard}", 3, 12, rng),
                "schedule": "paper",
                "ne_payoff": 3.976,
            }
    report = {"online": online}
    reproduce.plot_online_comparison(tmp_path / "online-comparison.png", report)
    reproduce.plot_online_learners(tmp_path / "online-learners.png", report)
    for guard in ("optimal", "irrational"):
        for suffix in ("", "-tuned-fql", "-improved"):
            d = tmp_path / f"train-{guard}{suffix}"
            d.mkdir()
            with open(d / "test_payoffs.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["run", "epoch", "payoff", "outcome"])
                for run in range(2):
                    for epoch in range(1, 6):
                        w.writerow([run, epoch, 4.0 + rng.random(), "captured"])
    reproduce.plot_learning_curves(tmp_path / "learning-curves.png", tmp_path)
    assert_fit(saved, 4)


def test_titles_wrap_after_semicolons_and_keep_a_plus_minus_b_together():
    from sim.plotting import new_figure, wrap_title

    ax = new_figure(7.0, 4.5).add_subplot()
    text = "Test payoff vs optimal guard (paper preset, arithmetic); final 11.792 +- 3.274"
    assert wrap_title(ax, text, 10) == (
        "Test payoff vs optimal guard (paper preset, arithmetic);\nfinal 11.792 +- 3.274"
    )
    long = "word " * 60
    assert all(len(line) <= 80 for line in wrap_title(ax, long, 10).split("\n"))


def test_the_regret_map_fits(tmp_path, saved):
    from learning.experiments.judge.regret import plot_regret_map

    plot_regret_map("straight", "optimal", tmp_path / "regret_map.png", cells=6)
    assert "regret_map.png" in saved
    assert_fit(saved, 1)


def test_the_guard_payoff_map_fits(tmp_path, saved):
    from learning.experiments.judge.guards import plot_guard_payoff_map
    from learning.presets import guard_preset

    config = guard_preset("improved", invader="ne", frame="radius-aware")
    zero = config.guard_table((np.zeros(225), np.zeros((225, config.facl.heading_sets))), {})
    grids = plot_guard_payoff_map(zero, "ne", tmp_path / "payoff_map.png", cells=6)
    assert len(grids) == 4 and "payoff_map.png" in saved
    assert_fit(saved, 1)


def test_the_exploitability_curve_fits(tmp_path, saved):
    from learning.experiments.runs.guard import plot_exploitability_curve

    side = {
        "mean": [0.9, 0.5, 0.4],
        "half_width": [0.2, 0.1, 0.1],
        "per_run": [[0.9, 0.5, 0.4]] * 2,
    }
    rec = {"n_starts": 200, "guard": side, "invader": side, "nash_conv": side}
    curve = {"epochs": [0, 5, 10], "responses": "analytic", "test": rec, "arena": rec}
    final = {
        k: {s: {"mean": 0.5} for s in ("guard", "invader", "nash_conv")} for k in ("test", "arena")
    }
    plot_exploitability_curve(tmp_path / "exploitability_curve.png", curve, final)
    assert "exploitability_curve.png" in saved
    assert_fit(saved, 1)
