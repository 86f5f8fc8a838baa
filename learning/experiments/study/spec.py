"""Study files: a base configuration plus axes to sweep, as declarative TOML.

A *study* asks how a sim-trained Q-table, or an invader learning online, fares as the world
changes: floor friction, a wet patch, tracker noise and latency, the drive's wheel-separation
multiplier, the guard, a traction drop in the middle of a session. The file says it::

    name = "traction"            # optional; default: the file's stem
    seed = 0                     # root of the SeedSequence every cell's seed is spawned from
    replicates = 3               # independent repetitions of every cell (own seeds)
    train = { preset = "paper", runs = 1, epochs = 400 }   # or: qtable = "path/to.npz"

    [base]                       # every cell starts from this (defaults: CONFIG_KEYS)
    backend = "physics"
    guard = "optimal"

    [measure]                    # what a cell measures; one cell per measure
    frozen = { games = 20 }      # the sim-trained table played greedily (paper 7.1)
    online = { games = 100 }     # an online session from a zero table (paper 7.2)

    [[sweep]]                    # cells = cartesian product of the axes (x measures x replicates)
    name = "friction"
    axes = { floor_friction = [1.0, 0.6, 0.2] }

    [[sweep]]
    name = "drop"
    set = { floor_friction = 1.0, drop_game = 50, drop_friction = 0.3 }
    measure = { frozen = { games = 100 }, online = { games = 100 } }

Keys of a cell (``[base]``, a sweep's ``set`` and ``axes``; :data:`CONFIG_KEYS`):
``backend`` (physics, kinematic), ``guard`` (optimal, irrational), ``teams`` (``"NvM"``,
default ``"1v1"``: ``N`` invaders sharing the one table against the ``M`` guards of the
``optimal`` or ``irrational`` guard team, on the kinematic model; a game's payoff is the team
payoff, its outcome every invader's, space-separated), ``robot_contact``
(``pass``: the chassis pass through each other and capture is the centre-distance rule, the
default; ``capture``: a chassis touch also counts as capture), ``floor_friction`` [-],
a wet patch ``patch_friction`` [-] with its extent ``patch_x_min``, ``patch_y_min``,
``patch_x_max``, ``patch_y_max`` [units], ``position_noise`` [m] and ``heading_noise`` [rad]
(tracker std), ``latency_ms`` (whole 10 ms periods), ``wheel_separation`` (the drive's
multiplier ``s``), ``substeps``, ``start_position_jitter`` [m], ``start_heading_jitter``
[rad], ``time_limit`` [s], and a traction drop ``drop_game`` (the first game on the new
floor; 0: none) with ``drop_friction`` [-]. Measurement options: ``games``,
``summary_last`` (the per-cell summary is over the last N games; 0: all; online default 20),
``learner`` (online: ``paper``, the paper's FQL, or ``improved``, the actor-critic; a warm
start must use the table's learner), ``warm_start`` (online: start from the sim-trained
table), ``schedule`` (online, FQL: ``paper``,
eq. 13 with the game as the epoch, or ``finetune``, which needs ``warm_start``; after a
traction drop a fine-tuned session starts over from the table it has learned: it probes its
level on the new floor first). ``checks.max_tilt_deg`` (default
30) is where a chassis counts as tipped over. With ``train``, the table is trained on the
kinematic model per guard the frozen cells play against (or vs ``train.guard``).

``[axes]`` at the top level is short for a single ``[[sweep]]`` named ``main``. A sweep may
``set`` base keys for its own cells and replace ``measure``. Every value is checked before
anything runs (:class:`ConfigError` naming the file and the key): unknown keys (with a close
match suggested), values out of range, an axis with no values, physics-only keys on the
kinematic backend, a drop past the end of a measurement.

Seeds: the cells are numbered in file order (sweeps, then the axes' product with the first
axis slowest, then measures, then replicates) and cell ``i`` draws its two seeds from child
``i`` of ``SeedSequence(seed)``: the seed of its evaluation or session and the seed of the
part after a traction drop (63-bit integers, so a cell can be replayed by hand with
``territory evaluate --seed`` / ``territory online --seed``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.online.config import ONLINE_PRESETS, ONLINE_SCHEDULES
from learning.experiments.online.outputs import LAST_N
from learning.presets import PRESETS
from sim.core.config import GameConfig
from sim.core.policies import GUARDS
from sim.physics import ROBOT_CONTACT, PhysicsParams, WetPatch
from sim.physics.params import (
    CALIBRATED_SEPARATION,
    ENGINES,
    FRICTION_RANGE,
    WHEEL_SEPARATION_RANGE,
)
from sim.physics.tracker import FILTERS, MAX_FILTER_ACCELERATION, MAX_LATENCY
from sim.team.rules import TEAM_GUARDS, parse_teams
from sim.util.limits import (
    MAX_CELLS,
    MAX_EPOCHS,
    MAX_GAMES,
    MAX_HEADING_NOISE,
    MAX_POSITION_NOISE,
    MAX_REPLICATES,
    MAX_RUNS,
    MAX_SEED,
)
from sim.util.validate import (
    ConfigError,
    check_choice,
    check_int,
    choice_error,
    difference_lines,
    integer_error,
    number_error,
    unknown_keys_error,
)

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

FORMAT = "territory-study"
"""``format`` field of a study's ``study.json``."""
FORMAT_VERSION = 1
"""Version of the normalised study layout; bumped when it changes incompatibly."""
MEASURES = ("frozen", "online")
"""What a cell can measure: the frozen-table evaluation (paper 7.1) or an online session
(paper 7.2)."""
BACKENDS = ("physics", "kinematic")
"""Backends a study can run on."""

_PHYSICS = PhysicsParams()
_GAME = GameConfig()
_PERIOD_MS = _GAME.dt * 1000.0
"""One control period [ms]: latencies are whole periods (docs/rules.md §4)."""


# -- the configuration keys ------------------------------------------------------------------


def _number(low: float, high: float, low_open: bool = False) -> Callable[[Any], str | None]:
    return partial(number_error, low=low, high=high, low_open=low_open)


def _integer(low: int, high: int) -> Callable[[Any], str | None]:
    return partial(integer_error, low=low, high=high)


def _choice(allowed: tuple[str, ...]) -> Callable[[Any], str | None]:
    return partial(choice_error, allowed=allowed)


def _latency(value: Any) -> str | None:
    error = _number(0.0, MAX_LATENCY * _PERIOD_MS)(value)
    if error:
        return error
    periods = value / _PERIOD_MS
    if abs(periods - round(periods)) > 1e-9:
        return f"must be a whole number of {_PERIOD_MS:g} ms control periods, got {value!r}"
    return None


def _teams(value: Any) -> str | None:
    try:
        parse_teams(value)
    except ConfigError as err:
        return str(err).removeprefix("teams: ")
    return None


@dataclass(frozen=True)
class Key:
    """One configuration key of a cell: its default, its allowed values, its unit."""

    default: Any
    """Value when neither the base nor a sweep sets it (``None``: absent)."""
    check: Callable[[Any], str | None]
    """Returns what is wrong with a value, or ``None``."""
    doc: str
    """What it is, with its unit."""
    physics_only: bool = True
    """Only the physics backend has it (it may not be set for the kinematic backend)."""


_A = _GAME.arena
CONFIG_KEYS: dict[str, Key] = {
    "backend": Key("physics", _choice(BACKENDS), "physics robots or ideal unicycles", False),
    "guard": Key("optimal", _choice(tuple(GUARDS)), "guard strategy (paper 3.1, 3.2)", False),
    "teams": Key(
        "1v1",
        _teams,
        "NvM: N invaders sharing one table against M guards (docs/rules.md §6)",
        False,
    ),
    "robot_contact": Key(
        _PHYSICS.robot_contact,
        _choice(ROBOT_CONTACT),
        "pass: the chassis pass through each other; capture: a touch is capture",
    ),
    "floor_friction": Key(
        _PHYSICS.floor_friction, _number(*FRICTION_RANGE), "tyre-floor friction coefficient [-]"
    ),
    "patch_friction": Key(
        None, _number(*FRICTION_RANGE), "wet patch friction [-] (absent: no patch)"
    ),
    "patch_x_min": Key(None, _number(0, _A), "wet patch left edge [units]"),
    "patch_y_min": Key(None, _number(0, _A), "wet patch bottom edge [units]"),
    "patch_x_max": Key(None, _number(0, _A), "wet patch right edge [units]"),
    "patch_y_max": Key(None, _number(0, _A), "wet patch top edge [units]"),
    "position_noise": Key(
        _PHYSICS.tracker.position_noise,
        _number(0, MAX_POSITION_NOISE),
        "tracker position noise, std on x and y [m]",
    ),
    "heading_noise": Key(
        _PHYSICS.tracker.heading_noise,
        _number(0, MAX_HEADING_NOISE),
        "tracker heading noise, std [rad]",
    ),
    "latency_ms": Key(
        round(_PHYSICS.tracker.latency * _PERIOD_MS), _latency, "tracker latency [ms]"
    ),
    "tracker_filter": Key(
        _PHYSICS.tracker.filter, _choice(FILTERS), "state estimator on the fixes (none, kalman)"
    ),
    "filter_acceleration": Key(
        _PHYSICS.tracker.filter_acceleration,
        _number(0, MAX_FILTER_ACCELERATION),
        "the Kalman filter's acceleration std [m/s^2]",
    ),
    "wheel_separation": Key(
        _PHYSICS.wheel_separation,
        _number(*WHEEL_SEPARATION_RANGE, True),
        "wheel-separation multiplier s [-]",
    ),
    "substeps": Key(_PHYSICS.substeps, _integer(1, 100), "physics steps per period [-]"),
    "start_position_jitter": Key(
        _PHYSICS.start_position_jitter,
        _number(0, MAX_POSITION_NOISE),
        "start placement std [m]",
        False,
    ),
    "start_heading_jitter": Key(
        _PHYSICS.start_heading_jitter,
        _number(0, MAX_HEADING_NOISE),
        "start heading std [rad]",
        False,
    ),
    "time_limit": Key(_GAME.time_limit, _number(0, 3600, True), "game time limit [s]", False),
    "drop_game": Key(0, _integer(0, 100_000), "first game on drop_friction (0: no drop) [-]"),
    "drop_friction": Key(None, _number(*FRICTION_RANGE), "floor friction from drop_game on [-]"),
    "engine": Key(
        _PHYSICS.engine,
        _choice(ENGINES),
        "physics engine (pybullet, mujoco; wheel_separation defaults to the engine's calibrated "
        "multiplier)",
    ),
}
"""Every key a cell has, in the order of the result table's columns."""
PATCH_KEYS = ("patch_friction", "patch_x_min", "patch_y_min", "patch_x_max", "patch_y_max")

_MEASURE_KEYS = {
    "frozen": {"games": 10, "summary_last": 0},
    "online": {
        "games": 100,
        "summary_last": LAST_N,
        "warm_start": False,
        "schedule": "paper",
        "learner": "paper",
    },
}
"""Options of each measurement and their defaults. ``summary_last``: the per-cell summary is
over the last N games (0: all games); an online session's default is the paper's last 20."""
_TOP_KEYS = (
    "name",
    "description",
    "seed",
    "replicates",
    "qtable",
    "train",
    "checks",
    "base",
    "measure",
    "axes",
    "sweep",
)
_TRAIN_KEYS = {"guard": None, "preset": "paper", "runs": 1, "epochs": 400, "seed": 0}
_CHECK_KEYS = {"max_tilt_deg": 30.0}
"""Game checks: a robot whose chassis tilts more than this from upright has tipped over."""
_SWEEP_KEYS = ("name", "axes", "set", "measure")


# -- the parsed study ------------------------------------------------------------------------


@dataclass(frozen=True)
class Cell:
    """One run of a study: a full configuration, one measurement, one replicate, two seeds."""

    index: int
    """Position in the study [-] (file order)."""
    sweep: str
    """Name of the sweep the cell belongs to."""
    params: dict[str, Any]
    """Every key of :data:`CONFIG_KEYS` (``None`` where absent or not applicable)."""
    measure: str
    """``frozen`` or ``online``."""
    options: dict[str, Any]
    """The measurement's options (``games``, ``summary_last``, ...)."""
    replicate: int
    """Replicate number [-]."""
    seed: int
    """Seed of the cell's evaluation or session (before a traction drop)."""
    drop_seed: int
    """Seed of the evaluation or session after a traction drop."""
    swept: tuple[str, ...] = ()
    """The keys this cell's sweep varies (its axes)."""

    def label(self) -> str:
        """The cell in one line, for messages: sweep, swept values, measure, replicate, seed."""
        values = ", ".join(f"{k}={self.params[k]}" for k in self.swept)
        fixed = ", ".join(
            f"{k}={v}" for k, v in self.params.items() if v is not None and k not in self.swept
        )
        return (
            f"cell {self.index} (sweep {self.sweep}{': ' + values if values else ''}; "
            f"{self.measure} x{self.options['games']}, replicate {self.replicate}, "
            f"seed {self.seed}; {fixed})"
        )

    def digest(self) -> str:
        """sha256 of everything that defines the cell's result (to recognise a stored cell)."""
        blob = json.dumps(
            [self.index, self.params, self.measure, self.options, self.seed, self.drop_seed],
            sort_keys=True,
        )
        return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True)
class StudySpec:
    """A checked study file."""

    name: str
    normal: dict[str, Any]
    """The normalised study (defaults filled in): what ``study.json`` holds and compares."""
    cells: tuple[Cell, ...]
    source: str = ""
    """The file it was read from (not part of its identity)."""
    qtable_path: str | None = None
    """Absolute path of the given Q-table, if any."""
    train: dict[str, Any] | None = None
    """Training settings (``guard`` ``None``: each cell's own guard), if no table is given."""
    checks: dict[str, Any] = field(default_factory=lambda: dict(_CHECK_KEYS))

    @property
    def needs_table(self) -> bool:
        """Some cell plays a sim-trained table (frozen, or an online warm start)."""
        return any(c.measure == "frozen" or c.options.get("warm_start") for c in self.cells)

    def table_guards(self) -> list[str]:
        """Guards a table must be trained against (one table if ``train.guard`` is set)."""
        if self.train is None:
            return []
        if self.train["guard"] is not None:
            return [self.train["guard"]]
        used = {
            c.params["guard"]
            for c in self.cells
            if c.measure == "frozen" or c.options.get("warm_start")
        }
        return sorted(used)


STUDY_FILES = Path(__file__).resolve().parent / "files"
"""The study files shipped with the package (``territory study NAME`` runs one by name)."""


def shipped_studies() -> dict[str, Path]:
    """``{name: file}`` of the shipped study files, by file name without ``.toml``."""
    return {p.stem: p for p in sorted(STUDY_FILES.glob("*.toml"))}


def study_path(given: str | os.PathLike[str]) -> Path:
    """The study file ``given`` names: a path to a file, or a shipped study's name."""
    p = Path(given)
    if p.is_file():
        return p
    shipped = shipped_studies()
    if str(given) in shipped:
        return shipped[str(given)]
    if p.suffix == ".toml" or p.parent != Path("."):
        raise ConfigError(f"{p}: no such study file")
    raise ConfigError(
        f"study: a study file or a shipped study ({', '.join(shipped)}), got {str(given)!r}"
    )


def load_study(path: str | os.PathLike[str]) -> StudySpec:
    """Read and check a study file, given as a path or a shipped study's name.

    :class:`ConfigError` (naming the file) if anything is off.
    """
    p = study_path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{p}: not valid TOML ({err})") from None
    return parse_study(data, source=str(p), default_name=p.stem, root=p.resolve().parent)


def parse_study(
    data: dict[str, Any],
    source: str = "<study>",
    default_name: str = "study",
    root: Path | None = None,
) -> StudySpec:
    """Check a study given as a dict (a parsed TOML file) and expand its cells.

    ``root`` is the directory relative ``qtable`` paths are taken from (the file's).
    """
    try:
        return _parse(data, default_name, root or Path.cwd(), source)
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None


def _parse(data: dict[str, Any], default_name: str, root: Path, source: str) -> StudySpec:
    _table(data, "")
    _known(data, _TOP_KEYS, "")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name or "/" in name:
        raise ConfigError(f"name: must be a non-empty string without '/', got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"description: must be a string, got {description!r}")
    seed = data.get("seed", 0)
    check_int("seed", seed, 0)
    replicates = data.get("replicates", 1)
    check_int("replicates", replicates, 1, MAX_REPLICATES)
    checks = _options(data.get("checks", {}), _CHECK_KEYS, "checks.")
    error = _number(0, 90, True)(checks["max_tilt_deg"])
    if error:
        raise ConfigError(f"checks.max_tilt_deg: {error}")
    base = _settings(data.get("base", {}), "base.")
    measure = _measures(data.get("measure"), "measure")
    sweeps = _sweeps(data)
    qtable_path, qtable_sha, train, table_learner = _table_source(data, root)

    cells: list[dict[str, Any]] = []
    normal_sweeps = []
    for sweep in sweeps:
        label = f"sweep {sweep['name']!r}"
        fixed = {**base, **_settings(sweep["set"], f"{label}: set.")}
        axes = sweep["axes"]
        sweep_measure = (
            measure
            if sweep["measure"] is None
            else _measures(sweep["measure"], f"{label}: measure")
        )
        if not sweep_measure:
            raise ConfigError(f"{label}: no measure; give [measure] frozen and/or online")
        names = list(axes)
        size = math.prod(len(axes[n]) for n in names) * len(sweep_measure) * replicates
        if len(cells) + size > MAX_CELLS:
            raise ConfigError(
                f"{label}: the study would have {len(cells) + size} cells or more; "
                f"at most {MAX_CELLS} (fewer axis values or replicates)"
            )
        for values in itertools.product(*(axes[n] for n in names)):
            params = cell_params({**fixed, **dict(zip(names, values, strict=True))}, label)
            for kind, options in sweep_measure.items():
                _check_drop(params, options, kind, label)
                _check_warm_learner(options, kind, table_learner, label)
                for replicate in range(replicates):
                    cells.append(
                        {
                            "sweep": sweep["name"],
                            "params": params,
                            "measure": kind,
                            "options": options,
                            "replicate": replicate,
                            "swept": tuple(names),
                        }
                    )
        normal_sweeps.append(
            {"name": sweep["name"], "set": fixed, "axes": axes, "measure": sweep_measure}
        )
    children = np.random.SeedSequence(seed).spawn(len(cells))
    built = []
    for i, (cell, child) in enumerate(zip(cells, children, strict=True)):
        # 63 bits: the seeds fit a signed 64-bit column (Parquet) and any SeedSequence.
        s, drop = (int(v >> np.uint64(1)) for v in child.generate_state(2, np.uint64))
        built.append(Cell(index=i, seed=s, drop_seed=drop, **cell))
    normal = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "name": name,
        "description": description,
        "seed": seed,
        "replicates": replicates,
        "qtable": None if qtable_path is None else {"path": qtable_path, "sha256": qtable_sha},
        "train": train,
        "checks": checks,
        # The defaults too: a study run under other defaults is another study.
        "defaults": {key: spec.default for key, spec in CONFIG_KEYS.items()},
        "base": base,
        "measure": measure,
        "sweeps": normal_sweeps,
    }
    normal = json.loads(json.dumps(normal))  # tuples to lists, as read back from study.json
    spec = StudySpec(name, normal, tuple(built), source, qtable_path, train, checks)
    if spec.needs_table and qtable_path is None and train is None:
        raise ConfigError(
            'a frozen measurement needs a sim-trained table: give qtable = "FILE.npz" or '
            'train = { preset = "paper", runs = 1, epochs = 400 }'
        )
    return spec


def _table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{where or 'the study'}: must be a table, got {value!r}")
    return value


def _known(data: dict[str, Any], allowed: Any, prefix: str) -> None:
    """Refuse keys not in ``allowed``, naming each (and a close match, if any).

    ``prefix`` is ``"context: dotted.path."``: the context leads the message, the path is put
    before every key named.
    """
    context, _, path = prefix.rpartition(": ")
    error = unknown_keys_error(data, allowed, path)
    if error is not None:
        raise ConfigError(f"{context}: {error}" if context else error)


def _options(data: Any, defaults: dict[str, Any], prefix: str) -> dict[str, Any]:
    _table(data, prefix.rstrip("."))
    _known(data, defaults, prefix)
    return {**defaults, **data}


def _settings(data: Any, prefix: str) -> dict[str, Any]:
    """Checked values of configuration keys (a base or a sweep's ``set``)."""
    _table(data, prefix.rstrip("."))
    _known(data, CONFIG_KEYS, prefix)
    for key, value in data.items():
        error = CONFIG_KEYS[key].check(value)
        if error:
            raise ConfigError(f"{prefix}{key}: {error}")
    return dict(data)


def _measures(data: Any, where: str) -> dict[str, dict[str, Any]]:
    if data is None:
        return {}
    _table(data, where)
    _known(data, MEASURES, f"{where}.")
    out = {}
    for kind in MEASURES:  # canonical order: frozen, then online
        if kind not in data:
            continue
        options = _options(data[kind], _MEASURE_KEYS[kind], f"{where}.{kind}.")
        prefix = f"{where}.{kind}."
        error = _integer(1, MAX_GAMES)(options["games"])
        if error:
            raise ConfigError(f"{prefix}games: {error}")
        if "summary_last" not in data[kind]:  # the default never asks for more games than run
            options["summary_last"] = min(options["summary_last"], options["games"])
        error = _integer(0, options["games"])(options["summary_last"])
        if error:
            raise ConfigError(f"{prefix}summary_last: {error} (0: all games)")
        if "warm_start" in options and not isinstance(options["warm_start"], bool):
            raise ConfigError(f"{prefix}warm_start: must be true or false")
        if "schedule" in options:
            error = _choice(ONLINE_SCHEDULES)(options["schedule"])
            if error:
                raise ConfigError(f"{prefix}schedule: {error}")
            if options["schedule"] == "finetune" and not options["warm_start"]:
                raise ConfigError(
                    f"{prefix}schedule: finetune refines the sim-trained table; "
                    "set warm_start = true"
                )
        if "learner" in options:
            error = _choice(ONLINE_PRESETS)(options["learner"])
            if error:
                raise ConfigError(f"{prefix}learner: {error}")
            if options["learner"] != "paper" and options["schedule"] != "paper":
                raise ConfigError(f"{prefix}schedule: {options['schedule']} is for FQL sessions")
        out[kind] = options
    return out


def _sweeps(data: dict[str, Any]) -> list[dict[str, Any]]:
    if "axes" in data and "sweep" in data:
        raise ConfigError("give either [axes] (one sweep) or [[sweep]] tables, not both")
    if "sweep" in data:
        raw = data["sweep"]
        if not isinstance(raw, list) or not raw:
            raise ConfigError("sweep: must be one or more [[sweep]] tables")
    else:
        raw = [{"name": "main", "axes": data.get("axes", {})}]
    sweeps, names = [], set()
    for i, entry in enumerate(raw):
        where = f"sweep {i + 1}"
        _table(entry, where)
        _known(entry, _SWEEP_KEYS, f"{where}: ")
        name = entry.get("name", f"sweep{i + 1}")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{where}: name must be a non-empty string, got {name!r}")
        if name in names:
            raise ConfigError(f"{where}: the name {name!r} is used twice")
        names.add(name)
        # The [axes] shorthand has no sweep to name in messages.
        where = f"sweep {name!r}" if "sweep" in data else ""
        at = f"{where}: " if where else ""
        axes = _table(entry.get("axes", {}), f"{at}axes")
        _known(axes, CONFIG_KEYS, f"{at}axes.")
        for key, values in axes.items():
            if not isinstance(values, list):
                raise ConfigError(f"{at}axes.{key}: must be a list of values, got {values!r}")
            if not values:
                raise ConfigError(f"{at}axes.{key}: the axis has no values")
            for value in values:
                error = CONFIG_KEYS[key].check(value)
                if error:
                    raise ConfigError(f"{at}axes.{key}: {error}")
            if len(set(map(repr, values))) != len(values):
                raise ConfigError(f"{at}axes.{key}: a value is listed twice")
        sweeps.append(
            {
                "name": name,
                "axes": axes,
                "set": entry.get("set", {}),
                "measure": entry.get("measure"),
            }
        )
    return sweeps


def cell_params(given: dict[str, Any], where: str) -> dict[str, Any]:
    """All keys of one cell, checked together (patch, drop, backend)."""
    params = {key: given.get(key, spec.default) for key, spec in CONFIG_KEYS.items()}
    if "wheel_separation" not in given:  # each engine's own calibrated drive
        params["wheel_separation"] = CALIBRATED_SEPARATION[params["engine"]]
    if params["teams"] != "1v1" and params["engine"] != "pybullet":
        raise ConfigError(f"{where}: the team game's robots run on pybullet only (engine)")
    try:  # the rules of its games, checked now, on either backend
        game_config(params)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    if params["teams"] != "1v1":
        _check_team_cell(params, where)
    if params["backend"] == "kinematic":
        physical = [k for k in given if CONFIG_KEYS[k].physics_only]
        if physical:
            raise ConfigError(
                f"{where}: {', '.join(physical)} only apply to the physics backend "
                '(backend = "kinematic")'
            )
        # Not applicable: blank, so the table does not show physics the cell did not have.
        return {k: (None if CONFIG_KEYS[k].physics_only else v) for k, v in params.items()}
    patch = [k for k in PATCH_KEYS if params[k] is not None]
    if patch:
        missing = [k for k in PATCH_KEYS[1:] if params[k] is None]
        if missing:
            raise ConfigError(f"{where}: a wet patch needs {', '.join(missing)} [units]")
        if params["patch_friction"] is None:
            params["patch_friction"] = WetPatch.__dataclass_fields__["friction"].default
    if params["drop_game"] and params["drop_friction"] is None:
        raise ConfigError(f"{where}: drop_game = {params['drop_game']} needs drop_friction")
    if not params["drop_game"] and params["drop_friction"] is not None:
        raise ConfigError(f"{where}: drop_friction needs drop_game (the first game on it)")
    try:
        physics_params(params)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    return params


def _check_team_cell(params: dict[str, Any], where: str) -> None:
    """A team cell: a guard team, and the kinematic model unless the robots' team is built."""
    teams = params["teams"]
    if params["guard"] not in TEAM_GUARDS:
        raise ConfigError(
            f"{where}: teams = {teams!r} takes guard = one of {', '.join(TEAM_GUARDS)}, "
            f"got {params['guard']!r}"
        )
    if params["backend"] != "kinematic":
        raise ConfigError(
            f'{where}: teams = {teams!r} runs on backend = "kinematic" in studies '
            "(the robots' team games are not measured by studies yet)"
        )


def _check_drop(params: dict[str, Any], options: dict[str, Any], kind: str, where: str) -> None:
    g = params["drop_game"]
    if g and not 2 <= g <= options["games"]:
        raise ConfigError(
            f"{where}: drop_game = {g} must lie in [2, {options['games']}] "
            f"(the {kind} measurement's games)"
        )


def _check_warm_learner(
    options: dict[str, Any], kind: str, table_learner: str | None, label: str
) -> None:
    """An online cell warm-started from the study's table must run that table's learner."""
    if kind != "online" or not options.get("warm_start") or table_learner is None:
        return
    wanted = ONLINE_PRESETS[options["learner"]]["learner"]
    if wanted != table_learner:
        raise ConfigError(
            f"{label}: online.warm_start: the table is a {table_learner} table, but "
            f"online.learner {options['learner']!r} runs {wanted}"
        )


def _table_source(
    data: dict[str, Any], root: Path
) -> tuple[str | None, str | None, Any, str | None]:
    """``(table file, its sha256, train settings, the table's learner)``; Nones where absent."""
    if "qtable" in data and "train" in data:
        raise ConfigError("give either qtable (a file) or train (settings), not both")
    if "qtable" in data:
        from learning.experiments.infra.checkpoint import file_sha256
        from learning.qtable import load_qtable

        value = data["qtable"]
        if not isinstance(value, str) or not value:
            raise ConfigError(f"qtable: must be a file path, got {value!r}")
        path = Path(value) if Path(value).is_absolute() else root / value
        learner = load_qtable(path).learner  # refuses a missing or malformed file, naming it
        return str(path.resolve()), file_sha256(path), None, learner
    if "train" not in data:
        return None, None, None, None
    train = _options(data["train"], _TRAIN_KEYS, "train.")
    if train["guard"] is not None:
        check_choice("train.guard", train["guard"], GUARDS)
    check_choice("train.preset", train["preset"], PRESETS)
    for key, high in (("runs", MAX_RUNS), ("epochs", MAX_EPOCHS), ("seed", MAX_SEED)):
        error = _integer(0 if key == "seed" else 1, high)(train[key])
        if error:
            raise ConfigError(f"train.{key}: {error}")
    return None, None, train, PRESETS[train["preset"]]().learner


# -- from a cell's keys to the objects that play it ------------------------------------------


def physics_params(params: dict[str, Any], floor_friction: float | None = None) -> PhysicsParams:
    """The :class:`PhysicsParams` of a cell (``floor_friction`` overrides, e.g. after a drop).

    On the kinematic backend only the start jitter matters (the sessions' jittered kinematic
    model); the rest stays at the defaults.
    """
    from sim.physics.tracker import TrackerParams

    jitter = {
        "start_position_jitter": params["start_position_jitter"],
        "start_heading_jitter": params["start_heading_jitter"],
    }
    if params["backend"] == "kinematic":
        return PhysicsParams(**jitter)
    patches = ()
    if params["patch_x_min"] is not None:
        patches = (
            WetPatch(
                params["patch_x_min"],
                params["patch_y_min"],
                params["patch_x_max"],
                params["patch_y_max"],
                params["patch_friction"],
            ),
        )
    physics = PhysicsParams(
        engine=params["engine"],
        robot_contact=params["robot_contact"],
        floor_friction=params["floor_friction"] if floor_friction is None else floor_friction,
        patches=patches,
        substeps=params["substeps"],
        wheel_separation=params["wheel_separation"],
        tracker=TrackerParams(
            position_noise=params["position_noise"],
            heading_noise=params["heading_noise"],
            latency=round(params["latency_ms"] / _PERIOD_MS),
            filter=params["tracker_filter"],
            filter_acceleration=params["filter_acceleration"],
        ),
        **jitter,
    )
    from sim.physics import check_patches

    check_patches(physics, game_config(params))
    return physics


def game_config(params: dict[str, Any]) -> GameConfig:
    """The rules of a cell's games (the defaults but for ``time_limit``)."""
    return GameConfig(time_limit=float(params["time_limit"]))


def spec_differences(stored: Any, requested: Any) -> list[str]:
    """The leaves where two normalised studies differ, as ``key: stored -> requested``."""
    return difference_lines(stored, requested, "study")


__all__ = [
    "BACKENDS",
    "CONFIG_KEYS",
    "MEASURES",
    "Cell",
    "StudySpec",
    "game_config",
    "load_study",
    "parse_study",
    "physics_params",
    "spec_differences",
]


def study_plan(spec: StudySpec) -> list[tuple[str, int, list[str], int]]:
    """Per sweep of ``spec``: ``(name, points, measures, replicates)``; its cells are the product.

    Nothing runs: the cells are those ``territory study`` would run, counted by sweep.
    """
    by_sweep: dict[str, list[Cell]] = {}
    for cell in spec.cells:
        by_sweep.setdefault(cell.sweep, []).append(cell)
    plan = []
    for name, cells in by_sweep.items():
        measures = sorted({c.measure for c in cells})
        replicates = len({c.replicate for c in cells})
        plan.append((name, len(cells) // (len(measures) * replicates), measures, replicates))
    return plan


def plan_markdown(specs: list[tuple[str, StudySpec]]) -> str:
    """The cells of each ``(file name, spec)`` as a table: a row per study, its sweeps in it."""
    lines = [
        "| study file | cells | sweeps: points x measures x replicates |",
        "| --- | ---: | --- |",
    ]
    for file, spec in specs:
        parts = [
            f"`{name}` {points} x {len(measures)} ({', '.join(measures)}) x {replicates}"
            for name, points, measures, replicates in study_plan(spec)
        ]
        lines.append(f"| `{file}` | {len(spec.cells)} | {'; '.join(parts)} |")
    return "\n".join(lines)
