"""The radius-aware team strategies against the paper's, from the default team starts.

For 2v1, 1v2, 2v2, 3v2, 2v3 and 3v3 (docs/rules.md §6, kinematic model, the team's default
starts, headings 0), the team payoff (the mean of the invaders' distances to T [units]; the
invaders minimise it) and how many invaders reached, for the four pairings of the pairwise-NE
invaders ``ne`` / ``ne-r`` against the assignment guards ``optimal`` / ``optimal-r``: the
paper's pair (``ne`` vs ``optimal``, pairwise values from ``P*``) is the baseline, and each
radius-aware side (pairwise values from ``M*``, the capture radius counted) is printed beside
it with its gain over the baseline. The games are deterministic: no seed. The ``ne`` / ``ne-r``
teams are benchmarks built from the two-player strategies, not proven equilibria of the team
game. ``--markdown`` prints the table docs/usage.md and docs/results.md hold
(``scripts/dev/check_docs.py --tables`` pastes it there).

    python scripts/measure/team_radius.py [--markdown]
"""

from __future__ import annotations

import argparse

from learning.cli.common import script_parser
from sim.core.config import GameConfig
from sim.team.game import CompiledTeamGames
from sim.team.rules import TeamConfig

SHAPES = ("2v1", "1v2", "2v2", "3v2", "2v3", "3v3")
PAIRS = (("ne", "optimal"), ("ne", "optimal-r"), ("ne-r", "optimal"), ("ne-r", "optimal-r"))
"""Invader team against guard team; the first is the paper's pair, the baseline."""


def run(shapes: tuple[str, ...] = SHAPES) -> dict[str, dict[tuple[str, str], tuple]]:
    """``{shape: {(invaders, guards): (team payoff [units], reached, N)}}``."""
    game = GameConfig()
    games = CompiledTeamGames(game)
    out = {}
    for shape in shapes:
        team = TeamConfig(shape, game=game)
        row = {}
        for invaders, guards in PAIRS:
            rec = games.play(team, invaders, guards)
            row[invaders, guards] = (rec.team_payoff, rec.reached, rec.n_invaders)
        out[shape] = row
    return out


def _cell(value: float, reached: int, n: int) -> str:
    return f"{value:.3f} ({reached} / {n})"


def markdown(rows: dict) -> str:
    """The Markdown table: one row per shape, one column per pairing."""
    lines = [
        "| shape | " + " | ".join(f"`{i}` vs `{g}`" for i, g in PAIRS) + " |",
        "| --- |" + " ---: |" * len(PAIRS),
    ]
    for shape, row in rows.items():
        lines.append(f"| {shape} | " + " | ".join(_cell(*row[pair]) for pair in PAIRS) + " |")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="print the Markdown table docs/usage.md and docs/results.md hold",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    rows = run()
    if args.markdown:
        print(markdown(rows))
        return
    print("radius-aware team strategies from the default team starts, kinematic model:")
    print("team payoff [units] (reached / N); invaders minimise it, guards maximise it")
    print("(ne / ne-r: pairwise-NE benchmarks from P* / M*, not proven equilibria of the team")
    print(" game; optimal / optimal-r: assignment by pairwise values from P* / M*)")
    print(f"  {'shape':<7}" + "".join(f"{f'{i} vs {g}':<22}" for i, g in PAIRS).rstrip())
    for shape, row in rows.items():
        print(f"  {shape:<7}" + "".join(f"{_cell(*row[p]):<22}" for p in PAIRS).rstrip())
    print()
    print("against the baseline ne vs optimal (the paper's pair), in the same process:")
    print("  guard gain = payoff(ne vs optimal-r) - baseline (> 0: optimal-r guards better)")
    print("  invader gain = baseline - payoff(ne-r vs optimal) (> 0: ne-r invaders better)")
    print(f"  {'shape':<7}{'baseline':<10}{'guard gain':<13}{'invader gain':<14}ne-r vs optimal-r")
    for shape, row in rows.items():
        base = row["ne", "optimal"][0]
        guard = row["ne", "optimal-r"][0] - base
        invader = base - row["ne-r", "optimal"][0]
        both = row["ne-r", "optimal-r"][0] / base
        print(f"  {shape:<7}{base:<10.3f}{guard:<+13.3f}{invader:<+14.3f}{both:.3f} x baseline")


if __name__ == "__main__":
    main()
