"""The league: every invader against every guard from every start of a start set (docs/rules.md §8).

A learner is judged from starts it never trained on, against every opponent there is. This
module holds the three **start sets** (:func:`start_set`: ``test``, the paper's test start;
``arena``, :data:`ARENA_SIZE` starts anywhere in the arena from a stream of their own;
``contested``, the arena starts the NE invader does not reach against the optimal guard), the
**entrants** (an analytic strategy by name, a table file of either side and either learner,
or an invader network saved by ``scripts/examples/train_sb3.py``: :func:`parse_entrants`), and the
**league** itself (:func:`play_league`): every pair played greedily from every start, the
payoff of each kept. Every judgement of docs/rules.md §8 is computed from those per-start
payoffs:

- the best analytic response per start (:func:`best_analytic`): against a guard, the lowest
  payoff any analytic invader gets from that start; against an invader, the highest any
  analytic guard gets;
- the regret of a learner to that response (:func:`regret`);
- the exploitability of a co-learned pair, in :mod:`learning.experiments.judge.exploitability`.

Every analytic strategy is always in a league, listed or not: a response set without them
would let a learner look strong against the one opponent it trained against.

Each game of a league row replays through ``territory play`` with the row's ``seed`` (the
tie-breaking of FQL tables, and on the robots the start jitter and tracker noise, are drawn
exactly as ``play`` draws them).
"""

from __future__ import annotations

import functools
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learning.deep_policy import Network, load_deep_policy
from learning.qtable import ACTable, QTable, QTableError, Table, load_qtable
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.policies import FIXED_INVADERS, GUARDS, Pose
from sim.core.rules import OUTCOME_NAMES
from sim.core.starts import ARENA_REGION
from sim.util import atomic
from sim.util.stats import mean_interval
from sim.util.validate import ConfigError

START_SETS = ("test", "arena", "contested")
"""The start sets a learner is judged on (docs/rules.md §8)."""
ARENA_SEED = 20_240_601
"""Entropy of the arena starts' generator: fixed and documented, so every league, regret and
exploitability figure on ``arena`` is over the same 200 starts."""
ARENA_STREAM = 1 << 24
"""Spawn key of the arena stream. Training runs draw from children ``(i,)`` of their seed
(``i`` below the most runs), best responses from ``(i, 2**22 + ...)``, tuning from their own
seeds: none of them is this stream, whatever seed they are given (a test checks it)."""
ARENA_SIZE = 200
"""Starts of the ``arena`` set [-]."""
ANALYTIC_INVADERS = ("ne", "ne-r", "straight")
"""The analytic invaders: every league holds them (the invader's best analytic response)."""
ANALYTIC_GUARDS = ("optimal", "optimal-r", "irrational")
"""The analytic guards: every league holds them (the guard's best analytic response)."""
LEAGUE_MARKER = "league.json"
"""The marker of a league directory (``territory league``)."""


# -- start sets ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Start:
    """Every player's start pose [units, rad]: ``N`` invaders, ``M`` guards (1 each for 1v1)."""

    invaders: tuple[Pose, ...]
    guards: tuple[Pose, ...]

    @property
    def pair(self) -> tuple[Pose, Pose]:
        """The two poses of a two-player start."""
        return self.invaders[0], self.guards[0]


def arena_generator(teams: str = "1v1") -> np.random.Generator:
    """The arena stream's generator (one per team shape; ``1v1`` the two-player set's)."""
    from sim.team.rules import parse_teams

    n, m = parse_teams(teams)
    key = (ARENA_STREAM,) if (n, m) == (1, 1) else (ARENA_STREAM, n, m)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(ARENA_SEED, spawn_key=key)))


def arena_starts(teams: str = "1v1", n: int = ARENA_SIZE) -> list[Start]:
    """The first ``n`` starts of the arena stream, headings 0 (docs/rules.md §8).

    Two players: :data:`sim.core.starts.ARENA_REGION` (uniform on the arena, drawn again until the
    start rules hold). Teams: :func:`sim.team.rules.draw_team_starts` (every player so drawn).
    """
    from sim.team.rules import draw_team_starts, parse_teams

    rng = arena_generator(teams)
    n_inv, n_grd = parse_teams(teams)
    if (n_inv, n_grd) == (1, 1):
        return [Start((i,), (g,)) for i, g in (ARENA_REGION.draw(rng) for _ in range(n))]
    return [Start(*draw_team_starts(rng, n_inv, n_grd)) for _ in range(n)]


def test_start(teams: str = "1v1") -> Start:
    """The test start: the paper's (5, 5) vs (5, 25), or a team shape's default starts."""
    from sim.team.rules import TeamConfig

    if teams == "1v1":
        return Start((Pose(*DEFAULT_INVADER_START, 0.0),), (Pose(*DEFAULT_GUARD_START, 0.0),))
    team = TeamConfig(teams)
    return Start(tuple(team.invader_starts), tuple(team.guard_starts))  # type: ignore[arg-type]


def start_set(name: str, teams: str = "1v1", game: GameConfig | None = None) -> list[Start]:
    """The starts of set ``name`` (:data:`START_SETS`) for ``teams``."""
    if name not in START_SETS:
        raise ConfigError(f"starts: must be one of {', '.join(START_SETS)}, got {name!r}")
    if name == "test":
        return [test_start(teams)]
    starts = arena_starts(teams)
    if name == "arena":
        return starts
    return [starts[k] for k in contested_indices(teams, game)]


def robot_starts(starts: Sequence[Start], game: GameConfig | None = None) -> list[Start]:
    """The ``starts`` at which every robot's chassis fits inside the walls (the robots' league).

    The start rules treat players as points; near a wall a chassis would start through it and
    may stay jammed (:mod:`sim.physics.placement`).
    """
    from sim.physics.placement import start_fits

    return [s for s in starts if start_fits((*s.invaders, *s.guards), game)]


@functools.lru_cache(maxsize=8)
def contested_indices(teams: str = "1v1", game: GameConfig | None = None) -> tuple[int, ...]:
    """Which arena starts are ``contested``: the NE invader does not reach vs the optimal guard.

    Teams: the starts from which not every NE invader reaches against the optimal guards.
    Kept once computed (the arena stream is fixed).
    """
    game = game or GameConfig()
    games = LeagueGames(game)
    ne, opt = Entrant("ne", "invader", "ne"), Entrant("optimal", "guard", "optimal")
    kept = []
    for k, s in enumerate(arena_starts(teams)):
        if teams == "1v1":
            outcomes = [games.play(ne, opt, s, 0)[1]]
        else:
            outcomes = _team_game(ne, opt, s, 0, game)[1].split(";")
        if any(o != "reached" for o in outcomes):
            kept.append(k)
    return tuple(kept)


# -- entrants -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Entrant:
    """One policy of a league: an analytic strategy, a table or a saved network, greedily."""

    label: str
    """How tables and figures name it: the strategy's name or the file as given."""
    side: str
    """``invader`` or ``guard``."""
    strategy: str | None = None
    """The analytic strategy's name (:data:`ANALYTIC_INVADERS`, :data:`ANALYTIC_GUARDS`)."""
    table: Table | Network | None = field(default=None, compare=False)
    """The table of a learned policy, or a saved deep RL invader."""

    @property
    def analytic(self) -> bool:
        """Whether this is one of the analytic strategies."""
        return self.strategy is not None

    @property
    def learner(self) -> str | None:
        """``fql``, ``facl`` (tables), ``ppo``, ``sac`` (networks); ``None`` if analytic."""
        return None if self.table is None else self.table.learner


def analytic(side: str) -> list[Entrant]:
    """Every analytic strategy of ``side``."""
    names = ANALYTIC_INVADERS if side == "invader" else ANALYTIC_GUARDS
    return [Entrant(n, side, n) for n in names]


def table_teams(table: Table | Network) -> str:
    """The team shape a table was trained for (``1v1`` when its file does not say)."""
    if isinstance(table, Network):
        return "1v1"
    training = table.meta.get("training")
    if isinstance(training, dict):
        return str(training.get("teams", "1v1"))
    return "1v1"


def parse_entrants(text: str, side: str, teams: str = "1v1") -> list[Entrant]:
    """The entrants of ``--invaders`` / ``--guards``: names and files, comma-separated.

    A file is a table (``.npz``) or, among the invaders, a network saved by
    ``scripts/examples/train_sb3.py`` (``.zip``, its record ``.json`` beside it).

    Every analytic strategy of ``side`` comes first, listed or not; then the tables in the
    order given. A one-line :class:`ConfigError` names the flag for an empty list, an unknown
    name, a file of the other side, a repeated entry, or a table trained for another team
    shape than ``teams``.
    """
    flag = f"--{side}s"
    names = ANALYTIC_INVADERS if side == "invader" else ANALYTIC_GUARDS
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise ConfigError(f"{flag}: an empty entry; give names ({', '.join(names)}) or files")
    if len(set(items)) != len(items):
        twice = next(t for t in items if items.count(t) > 1)
        raise ConfigError(f"{flag}: {twice!r} is listed twice")
    entrants = analytic(side)
    for item in items:
        if item in names:
            continue
        path = Path(item)
        if path.suffix == ".zip" and side == "invader":
            if teams != "1v1":
                raise ConfigError(f"{flag}: {item}: a saved network plays 1v1 only, not {teams}")
            entrants.append(Entrant(item, side, None, load_deep_policy(path, flag)))
            continue
        if path.suffix != ".npz" or not path.is_file():
            other = ANALYTIC_GUARDS if side == "invader" else ANALYTIC_INVADERS
            hint = f" ({item!r} is {'a guard' if side == 'invader' else 'an invader'})"
            raise ConfigError(
                f"{flag}: unknown policy {item!r}; allowed: {', '.join(names)} or a table file "
                f"(.npz; a saved network .zip among the invaders){hint if item in other else ''}"
            )
        try:
            table = load_qtable(path, role=side)
        except QTableError as err:
            raise ConfigError(f"{flag}: {err}") from None
        trained = table_teams(table)
        if trained != teams:
            raise ConfigError(
                f"{flag}: {item} was trained for --teams {trained}, not {teams}; give "
                f"--teams {trained} or a table of that shape"
            )
        if teams != "1v1" and side == "guard":
            raise ConfigError(f"{flag}: {item}: the team game takes analytic guards only")
        entrants.append(Entrant(item, side, None, table))
    return entrants


# -- playing ------------------------------------------------------------------------------------


def play_seeds(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The invader's and the guard's tie-breaking generators of ``territory play --seed S``."""
    guard_seq = np.random.SeedSequence(seed).spawn(3)[2]
    return np.random.default_rng(seed), np.random.default_rng(guard_seq)


class LeagueGames:
    """Plays one kinematic game of any two entrants, with compiled loops where there are any.

    Every pair runs in a compiled loop: analytic against analytic, a table against an analytic
    guard, an analytic invader against a guard table, two tables of one learner, and an FQL
    table against an actor-critic one (:class:`learning.kernels.guard.MixedPairGames`). Not
    thread-safe.
    """

    def __init__(self, game: GameConfig) -> None:
        self.game = game
        self._cache: dict[tuple, Any] = {}

    def _get(self, key: tuple, build: Callable[[], Any]) -> Any:
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    def play(self, inv: Entrant, grd: Entrant, start: Start, seed: int) -> tuple[float, str]:
        """``(payoff [units], outcome)`` of one greedy game from ``start``."""
        from learning.guard import FRAMES
        from learning.kernels.guard import LEARNING_INVADER, PairGames
        from learning.kernels.pair import CompiledACGames, CompiledGames
        from sim.core.policies import INVADER_FQL

        i0, g0 = start.pair
        rng_i, rng_g = play_seeds(seed)
        it, gt = inv.table, grd.table
        if isinstance(it, Network):
            return _network_game(it, grd, i0, g0, rng_g, self.game)
        if gt is None:
            gcode = GUARDS[grd.strategy]  # type: ignore[index]
            if it is None:
                games = self._get(("fixed",), lambda: CompiledGames(self.game))
                code, _, value = games.play(FIXED_INVADERS[inv.strategy], gcode, i0, g0)
            elif isinstance(it, QTable):
                games = self._get(("fixed",), lambda: CompiledGames(self.game))
                q = it.q.copy()
                code, _, value = games.play(
                    INVADER_FQL, gcode, i0, g0, q, it.greedy_factors(), rng_i
                )
            else:
                hs = it.facl.heading_sets
                games = self._get(("ac", hs), lambda: CompiledACGames(hs, self.game))
                code, _, value, _ = games.play(
                    gcode, i0, g0, it.actor.copy(), it.critic.copy(), it.facl.greedy(), rng_i
                )
            return float(value), OUTCOME_NAMES[code]
        frame = FRAMES[gt.meta.get("frame", "relative")]
        g_tables, g_greedy, g_hs = _arrays(gt)
        if it is None:
            key = ("pair", gt.learner, g_hs, 8)
            games = self._get(key, lambda: PairGames(gt.learner, (g_hs, 8), self.game))
            code, _, value, _ = games.play(
                FIXED_INVADERS[inv.strategy], i0, g0, g_tables, g_greedy, rng_g, frame=frame
            )
            return float(value), OUTCOME_NAMES[code]
        i_tables, i_greedy, i_hs = _arrays(it)
        if it.learner == gt.learner:
            key = ("pair", gt.learner, g_hs, i_hs)
            games = self._get(key, lambda: PairGames(gt.learner, (g_hs, i_hs), self.game))
            code, _, value, _ = games.play(
                LEARNING_INVADER, i0, g0, g_tables, g_greedy, rng_g,
                i_tables, i_greedy, rng_i, frame,
            )  # fmt: skip
            return float(value), OUTCOME_NAMES[code]
        from learning.kernels.guard import MixedPairGames

        fql_t, ac_t = (it, gt) if isinstance(it, QTable) else (gt, it)
        fql_rng, ac_rng = (rng_i, rng_g) if isinstance(it, QTable) else (rng_g, rng_i)
        hs = ac_t.facl.heading_sets
        games = self._get(("mixed", hs), lambda: MixedPairGames(hs, self.game))
        code, _, value = games.play(
            isinstance(it, QTable), i0, g0,
            (fql_t.q.copy(), fql_t.greedy_factors(), fql_rng),
            (ac_t.actor.copy(), ac_t.critic.copy(), ac_t.facl.greedy(), ac_rng),
            frame,
        )  # fmt: skip
        return float(value), OUTCOME_NAMES[code]


def _network_game(
    policy: Network, grd: Entrant, i0: Pose, g0: Pose, rng_g: np.random.Generator, game: Any
) -> tuple[float, str]:
    """A saved network's kinematic game (plain Python: the network runs in torch)."""
    from sim.core.game import play_game
    from sim.core.policies import Guard
    from sim.registry import make_backend

    guard = Guard(game, grd.strategy) if grd.table is None else grd.table.greedy_guard(game, rng_g)
    backend = make_backend("kinematic", game, rng=np.random.default_rng(0))
    rec = play_game(backend, policy.greedy_invader(game), guard, i0, g0)
    return float(rec.payoff), rec.outcome


def _arrays(table: Table) -> tuple[tuple[np.ndarray, ...], Any, int]:
    """Copies of a table's arrays, its greedy factors, its critic's heading sets (FQL: 8)."""
    if isinstance(table, ACTable):
        return (
            (table.actor.copy(), table.critic.copy()),
            table.facl.greedy(),
            table.facl.heading_sets,
        )
    return (table.q.copy(),), table.greedy_factors(), 8


def _team_game(inv: Entrant, grd: Entrant, start: Start, seed: int, game: GameConfig) -> tuple:
    """``(team payoff [units], outcomes)`` of one kinematic team game from ``start``."""
    from learning.train.team import greedy_team_games
    from sim.team.game import CompiledTeamGames

    inv_a = np.array(start.invaders, dtype=np.float64).reshape(-1, 3)
    grd_a = np.array(start.guards, dtype=np.float64).reshape(-1, 3)
    teams = f"{inv_a.shape[0]}v{grd_a.shape[0]}"
    if inv.table is None:
        from sim.team.rules import TeamConfig

        team = TeamConfig(teams, tuple(start.invaders), tuple(start.guards), game)
        rec = CompiledTeamGames(game).play(team, inv.strategy, grd.strategy)  # type: ignore[arg-type]
    else:
        rec = greedy_team_games(inv.table, teams, grd.strategy, 1, seed, game, (inv_a, grd_a))[0]  # type: ignore[arg-type]
    return float(rec.team_payoff), ";".join(rec.outcomes)


def _physics_game(task: tuple) -> tuple[float, str]:
    """One physics game of a league (a worker's task): ``(payoff [units], outcome)``."""
    inv, grd, start, seed, params, game = task
    from sim.core.game import play_game
    from sim.core.policies import FixedInvader, Guard
    from sim.registry import make_backend

    rng_i, rng_g = play_seeds(seed)
    world = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed).spawn(2)[1]))
    backend = make_backend("physics", game, rng=world, params=params)
    try:
        if inv.table is None:
            invader = FixedInvader(game, inv.strategy)
        else:
            invader = inv.table.greedy_invader(game, rng_i)
        guard = (
            Guard(game, grd.strategy) if grd.table is None else grd.table.greedy_guard(game, rng_g)
        )
        i0, g0 = start.pair
        rec = play_game(backend, invader, guard, i0, g0)
    finally:
        backend.close()
    return float(rec.payoff), rec.outcome


def _unit_key(inv: Entrant, grd: Entrant, start: Start, seed: int, params: Any) -> str:
    """A digest of everything one physics game depends on (its file name in ``units/``)."""
    import hashlib
    import json
    from dataclasses import asdict

    h = hashlib.sha256()
    for e in (inv, grd):
        h.update(f"{e.side}:{e.strategy}".encode())
        if isinstance(e.table, Network):
            h.update(e.table.digest())
        elif e.table is not None:
            for name in ("q", "actor", "critic"):
                if hasattr(e.table, name):
                    h.update(np.ascontiguousarray(getattr(e.table, name)).tobytes())
            h.update(json.dumps(e.table.meta, sort_keys=True, default=str).encode())
    h.update(np.array([v for p in (*start.invaders, *start.guards) for v in p]).tobytes())
    h.update(str(seed).encode())
    h.update(json.dumps(asdict(params) if params is not None else None, default=str).encode())
    return h.hexdigest()[:24]


def _cached(units: Path, key: str) -> tuple[float, str] | None:
    """A physics game kept in ``units/`` by an earlier run, or None."""
    import json

    try:
        stored = json.loads((units / f"{key}.json").read_text())
        return float(stored["payoff"]), str(stored["outcome"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


# -- the league ---------------------------------------------------------------------------------


@dataclass
class League:
    """Every pair's payoff from every start: ``payoffs[i, g, s]`` [units], outcomes alike."""

    invaders: list[Entrant]
    guards: list[Entrant]
    starts: list[Start]
    start_set: str
    payoffs: np.ndarray
    outcomes: np.ndarray
    """``object[i, g, s]``: ``captured``, ``reached``, ``timeout`` (teams: per invader, ``;``)."""
    seeds: np.ndarray
    """``int[s]``: the ``territory play --seed`` that replays start ``s``'s games."""
    backend: str = "kinematic"
    teams: str = "1v1"

    def index(self, side: str, label: str) -> int:
        """The row (invader) or column (guard) of the entrant called ``label``."""
        names = [e.label for e in (self.invaders if side == "invader" else self.guards)]
        return names.index(label)

    def subset(self, keep: Sequence[int], name: str) -> League:
        """The same league on starts ``keep`` only (e.g. the contested starts of ``arena``)."""
        k = list(keep)
        return League(
            self.invaders, self.guards, [self.starts[i] for i in k], name,
            self.payoffs[:, :, k], self.outcomes[:, :, k], self.seeds[k], self.backend,
            self.teams,
        )  # fmt: skip

    def reached(self) -> np.ndarray:
        """Share of games in which every invader reached, ``[i, g]`` [-]."""
        done = np.vectorize(lambda o: all(x == "reached" for x in o.split(";")))(self.outcomes)
        return done.mean(axis=2)


def play_league(
    invaders: Sequence[Entrant],
    guards: Sequence[Entrant],
    starts: Sequence[Start],
    start_set_name: str = "",
    seed: int = 0,
    backend: str = "kinematic",
    params: Any = None,
    game: GameConfig | None = None,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    units: Path | None = None,
) -> League:
    """Play every invader against every guard from every start, greedily.

    On the kinematic model the games run in this process, pair by pair over ``workers``
    threads (compiled; a 6 x 6 league on the arena set takes seconds); on the robots every
    game is a task of :mod:`learning.train.pool` over ``workers`` processes, start ``k`` with the
    world seed ``seed + k`` (the same start jitter and tracker noise for every pair). Teams
    play on the kinematic model. With ``units``, each physics game is kept there as it ends
    (``KEY.json``) and not played again by a rerun with the same entrants, start, seed and
    physics: an interrupted league resumes.
    """
    from sim.team.rules import parse_teams

    game = game or GameConfig()
    if not starts:
        raise ConfigError("starts: the start set is empty")
    n_inv, n_grd = len(starts[0].invaders), len(starts[0].guards)
    teams = f"{n_inv}v{n_grd}"
    parse_teams(teams)
    shape = (len(invaders), len(guards), len(starts))
    payoffs = np.zeros(shape)
    outcomes = np.empty(shape, dtype=object)
    physics = backend == "physics"
    seeds = np.array([seed + k if physics else seed for k in range(len(starts))], dtype=np.int64)
    total = math.prod(shape)
    if physics:
        if teams != "1v1":
            raise ConfigError("backend: a team league plays on the kinematic model")
        from learning.train.pool import run_tasks

        every = [
            (a, b, k) for a in range(shape[0]) for b in range(shape[1]) for k in range(shape[2])
        ]
        keys = {
            c: _unit_key(invaders[c[0]], guards[c[1]], starts[c[2]], int(seeds[c[2]]), params)
            for c in every
        }
        todo = []
        for c in every:
            stored = _cached(units, keys[c]) if units is not None else None
            if stored is None:
                todo.append(c)
            else:
                payoffs[c], outcomes[c] = stored
        done = total - len(todo)
        tasks = [
            (invaders[a], guards[b], starts[k], int(seeds[k]), params, game) for a, b, k in todo
        ]
        for n, (value, outcome) in run_tasks(_physics_game, tasks, workers):
            c = todo[n]
            payoffs[c], outcomes[c] = value, outcome
            if units is not None:
                atomic.write_json(units / f"{keys[c]}.json", {"payoff": value, "outcome": outcome})
            done += 1
            if progress is not None:
                progress(done, total)
    else:
        _play_kinematic(
            invaders, guards, starts, seed, game, teams, payoffs, outcomes, workers, progress
        )
    return League(
        list(invaders), list(guards), list(starts), start_set_name, payoffs, outcomes, seeds,
        backend, teams,
    )  # fmt: skip


def _play_kinematic(
    invaders: Sequence[Entrant],
    guards: Sequence[Entrant],
    starts: Sequence[Start],
    seed: int,
    game: GameConfig,
    teams: str,
    payoffs: np.ndarray,
    outcomes: np.ndarray,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> None:
    """Fill ``payoffs`` and ``outcomes`` pair by pair, over ``workers`` threads.

    The compiled loops release the GIL, so threads run them side by side; each thread keeps
    its own compiled games (they are not thread-safe). A game depends on its pair, start and
    seed only, so the numbers are the same on any number of threads.
    """
    import threading
    from concurrent.futures import ThreadPoolExecutor

    local = threading.local()
    lock = threading.Lock()
    done = [0]
    total = payoffs.size

    def pair(ab: tuple[int, int]) -> None:
        a, b = ab
        games = getattr(local, "games", None)
        if games is None:
            games = local.games = LeagueGames(game)
        inv, grd = invaders[a], guards[b]
        for k, start in enumerate(starts):
            if teams == "1v1":
                value, outcome = games.play(inv, grd, start, seed)
            else:
                value, outcome = _team_game(inv, grd, start, seed, game)
            payoffs[a, b, k], outcomes[a, b, k] = value, outcome
        with lock:
            done[0] += len(starts)
            if progress is not None:
                progress(done[0], total)

    every = [(a, b) for a in range(len(invaders)) for b in range(len(guards))]
    if workers <= 1:
        for ab in every:
            pair(ab)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(pair, every))


# -- judgements ---------------------------------------------------------------------------------


def best_analytic(league: League, side: str) -> tuple[np.ndarray, np.ndarray]:
    """The best analytic response per start, and who gives it.

    ``side="invader"``: against each guard ``g``, ``A_I(g, s)``, the lowest payoff of any
    analytic invader from start ``s`` (``[g, s]``), and the index of that invader; ``"guard"``:
    against each invader, ``A_G(i, s)``, the highest of any analytic guard (``[i, s]``).
    """
    if side == "invader":
        rows = [k for k, e in enumerate(league.invaders) if e.analytic]
        values = league.payoffs[rows]  # [a, g, s]
        pick = np.argmin(values, axis=0)
        return np.min(values, axis=0), np.asarray(rows)[pick]
    cols = [k for k, e in enumerate(league.guards) if e.analytic]
    values = league.payoffs[:, cols]  # [i, a, s]
    pick = np.argmax(values, axis=1)
    return np.max(values, axis=1), np.asarray(cols)[pick]


def regret_stats(regrets: np.ndarray) -> dict[str, Any]:
    """Mean (with its 95 % t interval over starts), p90, max, and the share of starts won.

    ``beats_every_analytic``: the share of starts with a negative regret (the learner did
    better than every analytic strategy there).
    """
    r = np.asarray(regrets, dtype=np.float64)
    mean = mean_interval(r)
    return {
        "mean": mean["mean"],
        "half_width": mean["half_width"],
        "p90": float(np.percentile(r, 90)),
        "max": float(np.max(r)),
        "beats_every_analytic": float(np.mean(r < 0.0)),
        "n": int(r.size),
    }


def regret(league: League, side: str, label: str, opponent: str) -> dict[str, Any]:
    """Regret of entrant ``label`` of ``side`` against ``opponent``, per docs/rules.md §8.

    An invader's regret per start is its payoff minus ``A_I(opponent, s)`` (it minimises); a
    guard's is ``A_G(opponent, s)`` minus its payoff. Beside it, the regret to the paper's
    NE benchmark alone (the NE invader, or the optimal guard), as earlier versions reported it.
    """
    if side == "invader":
        a, g = league.index("invader", label), league.index("guard", opponent)
        best, _ = best_analytic(league, "invader")
        mine = league.payoffs[a, g]
        ne = league.payoffs[league.index("invader", "ne"), g]
        per_start, to_ne = mine - best[g], mine - ne
    else:
        a, g = league.index("invader", opponent), league.index("guard", label)
        best, _ = best_analytic(league, "guard")
        mine = league.payoffs[a, g]
        opt = league.payoffs[a, league.index("guard", "optimal")]
        per_start, to_ne = best[a] - mine, opt - mine
    return {
        "entrant": label,
        "opponent": opponent,
        "start_set": league.start_set,
        "to_best_analytic": regret_stats(per_start),
        "to_benchmark": regret_stats(to_ne),
        "mean_payoff": float(np.mean(mine)),
    }


def cells(league: League) -> list[dict[str, Any]]:
    """One record a pair: the mean payoff, the 95 % half width over starts, the share reached."""
    reached = league.reached()
    out = []
    for a, inv in enumerate(league.invaders):
        for b, grd in enumerate(league.guards):
            stat = mean_interval(league.payoffs[a, b])
            out.append(
                {
                    "invader": inv.label,
                    "guard": grd.label,
                    "mean": stat["mean"],
                    "half_width": stat["half_width"],
                    "reached": float(reached[a, b]),
                }
            )
    return out


def summary(league: League) -> dict[str, Any]:
    """The league's JSON record: its cells, and every learner's regret to the analytic ones."""
    record: dict[str, Any] = {
        "start_set": league.start_set,
        "n_starts": len(league.starts),
        "teams": league.teams,
        "backend": league.backend,
        "arena_seed": ARENA_SEED,
        "invaders": [e.label for e in league.invaders],
        "guards": [e.label for e in league.guards],
        "cells": cells(league),
    }
    best_i, by_i = best_analytic(league, "invader")
    best_g, by_g = best_analytic(league, "guard")
    record["best_analytic_invader"] = {
        g.label: {
            "mean": float(best_i[b].mean()),
            "by": shares([league.invaders[k].label for k in by_i[b]]),
        }
        for b, g in enumerate(league.guards)
    }
    record["best_analytic_guard"] = {
        i.label: {
            "mean": float(best_g[a].mean()),
            "by": shares([league.guards[k].label for k in by_g[a]]),
        }
        for a, i in enumerate(league.invaders)
    }
    regrets = []
    for inv in league.invaders:
        if not inv.analytic:
            for g in ANALYTIC_GUARDS:
                regrets.append({"side": "invader", **regret(league, "invader", inv.label, g)})
    for grd in league.guards:
        if not grd.analytic:
            for i in ANALYTIC_INVADERS:
                regrets.append({"side": "guard", **regret(league, "guard", grd.label, i)})
    record["regrets"] = regrets
    return record


def shares(labels: Sequence[str]) -> dict[str, float]:
    """How often each label occurs [-], most frequent first."""
    names, counts = np.unique(np.asarray(labels, dtype=object).astype(str), return_counts=True)
    order = np.argsort(-counts, kind="stable")
    return {str(names[k]): float(counts[k] / len(labels)) for k in order}


# -- files --------------------------------------------------------------------------------------


def league_csv(league: League) -> str:
    """``league.csv``: one row per pair and start, every player's start pose and the seed."""
    n_inv, n_grd = len(league.starts[0].invaders), len(league.starts[0].guards)
    if league.teams == "1v1":
        poses = ["invader_x", "invader_y", "invader_phi", "guard_x", "guard_y", "guard_phi"]
    else:
        poses = [f"invader{k}_{c}" for k in range(n_inv) for c in ("x", "y", "phi")]
        poses += [f"guard{k}_{c}" for k in range(n_grd) for c in ("x", "y", "phi")]
    buf = io.StringIO()
    buf.write(",".join(["invader", "guard", "start", *poses, "seed", "payoff", "outcome"]) + "\n")
    for a, inv in enumerate(league.invaders):
        for b, grd in enumerate(league.guards):
            for k, s in enumerate(league.starts):
                coords = [f"{v:.17g}" for p in (*s.invaders, *s.guards) for v in p]
                row = [
                    _csv(inv.label), _csv(grd.label), str(k), *coords, str(league.seeds[k]),
                    f"{league.payoffs[a, b, k]:.17g}", league.outcomes[a, b, k],
                ]  # fmt: skip
                buf.write(",".join(row) + "\n")
    return buf.getvalue()


def _csv(text: str) -> str:
    return f'"{text}"' if ("," in text or '"' in text) else text


def matrix_csv(league: League) -> str:
    """``matrix.csv``: a row per invader and guard with the mean payoff and the share reached."""
    buf = io.StringIO()
    buf.write("invader,guard,mean,half_width,reached,n_starts\n")
    for c in cells(league):
        hw = "" if c["half_width"] is None else f"{c['half_width']:.6g}"
        buf.write(
            f"{_csv(c['invader'])},{_csv(c['guard'])},{c['mean']:.6f},{hw},"
            f"{c['reached']:.4f},{len(league.starts)}\n"
        )
    return buf.getvalue()


def plot_matrix(league: League, path: Path) -> None:
    """``matrix.png``: the cross-play matrix, mean payoff and share reached per cell.

    Outlined: per guard column, the analytic invader with the lowest mean (its best analytic
    response, solid); per invader row, the analytic guard with the highest (dashed).
    """
    from matplotlib.patches import Rectangle

    from sim.plotting import new_figure, save_figure

    means = league.payoffs.mean(axis=2)
    reached = league.reached()
    ni, ng = means.shape
    fig = new_figure(1.6 + 1.5 * ng, 1.2 + 0.6 * ni, constrained=False)
    ax = fig.add_subplot()
    image = ax.imshow(means, cmap="viridis_r", aspect="auto")
    for a in range(ni):
        for b in range(ng):
            dark = means[a, b] > np.nanmean(means)
            ax.text(
                b, a, f"{means[a, b]:.3f}\n{100 * reached[a, b]:.0f} % reached", ha="center",
                va="center", fontsize=7, color="k" if dark else "w",
            )  # fmt: skip
    inv_rows = [k for k, e in enumerate(league.invaders) if e.analytic]
    grd_cols = [k for k, e in enumerate(league.guards) if e.analytic]
    for b in range(ng):
        a = inv_rows[int(np.argmin(means[inv_rows, b]))]
        ax.add_patch(Rectangle((b - 0.5, a - 0.5), 1, 1, fill=False, lw=2.0, ec="C3"))
    for a in range(ni):
        b = grd_cols[int(np.argmax(means[a, grd_cols]))]
        ax.add_patch(
            Rectangle((b - 0.45, a - 0.45), 0.9, 0.9, fill=False, lw=1.5, ec="C1", ls="--")
        )
    ax.set_xticks(range(ng), [_short(e.label) for e in league.guards], rotation=20, fontsize=8)
    ax.set_yticks(range(ni), [_short(e.label) for e in league.invaders], fontsize=8)
    ax.set_xlabel("guard")
    ax.set_ylabel("invader")
    ax.set_title(
        f"league on {league.start_set or 'the given starts'} ({len(league.starts)} starts, "
        f"{league.teams}, {league.backend}); red: best analytic invader, "
        "orange: best analytic guard",
        fontsize=8,
    )
    fig.colorbar(image, ax=ax, label="mean payoff [units]")
    save_figure(fig, path)


def _short(label: str) -> str:
    return label if len(label) <= 18 else "..." + label[-15:]


def write_league(
    league: League, out: Path, force: bool = False, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write ``league.csv``, ``matrix.csv``, ``matrix.png`` and ``summary.json`` into ``out``.

    Written beside ``out`` and moved in together (:func:`sim.util.atomic.staged_dir`); a directory
    holding another kind of run, or (without ``force``) an earlier league, is refused first.
    ``extra`` entries join the summary (how the starts were chosen, say).
    """
    check_league_out(out, force)
    record = {**summary(league), **(extra or {})}
    with atomic.staged_dir(out) as stage:
        atomic.write_text(stage / "league.csv", league_csv(league))
        atomic.write_text(stage / "matrix.csv", matrix_csv(league))
        plot_matrix(league, stage / "matrix.png")
        record["files"] = {
            name: str(out / name) for name in ("league.csv", "matrix.csv", "matrix.png")
        }
        record["files"]["summary"] = str(out / "summary.json")
        atomic.write_json(stage / LEAGUE_MARKER, {"kind": "league", "start_set": league.start_set})
        atomic.write_json(stage / "summary.json", record)
    return record


def check_league_out(out: Path, force: bool) -> None:
    """Refuse ``out`` before any game: a run of another kind, or an earlier league."""
    from learning.experiments.infra.outdir import claim

    claim(Path(out), LEAGUE_MARKER)
    if not force and (Path(out) / LEAGUE_MARKER).is_file():
        raise ConfigError(
            f"--out: {out} already holds a league; choose another directory or pass --force"
        )
