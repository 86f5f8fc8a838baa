"""The paper's results as checks: each with the project's value, its interval and a tolerance.

Every result the paper reports is one :class:`Claim`. Its tolerance (:attr:`Claim.rule`) is
written down in ``docs/rules.md`` §5, derived from the paper's own spread where the paper gives
one and a fixed tolerance where it gives none. The tolerances were written after the figures
they judge had first been measured (the README held those figures already), and are kept
fixed from then on: a later figure that falls outside one is shown failing.
:meth:`Claim.judge` computes ``holds`` from the measured values and nothing else, so a result
that does not reproduce shows as not holding. The arithmetic of each check takes plain
numbers (:attr:`Claim.inputs` pulls them out of a reproduction's report), so a test can hand it
a result that must pass and one that must fail.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from sim.util.stats import mean_interval

WITHIN = 0.5
"""The one threshold of "close" [units]: a table's payoff on the robots within this of its
model payoff (the paper's spread over its lab games, 0.5 sd) is close to it."""

Z95 = 1.959963984540054
"""Two-sided 95 % quantile of the standard normal [-]."""


@dataclass(frozen=True)
class Verdict:
    """What a check found: the project's value, its 95 % interval and whether it holds."""

    value: str
    interval: str
    holds: bool


def _interval(values: Sequence[float], digits: int = 2) -> tuple[dict[str, Any], str]:
    s = mean_interval(values)
    if s["half_width"] is None:
        return s, "-"
    return s, f"[{s['ci_low']:.{digits}f}, {s['ci_high']:.{digits}f}]"


def _standard_error(s: dict[str, Any]) -> float:
    return 0.0 if s["sd"] is None else s["sd"] / math.sqrt(s["n"])


def within_fixed(paper: float, tolerance: float) -> Callable[[dict[str, Any]], Verdict]:
    """A single exact value within ``tolerance`` of the paper's [units]."""

    def judge(x: dict[str, Any]) -> Verdict:
        value = float(x["value"])
        return Verdict(f"{value:.3f}", "-", abs(value - paper) <= tolerance)

    return judge


def mean_like_paper(paper: float, paper_sd: float | None, paper_n: int | None):
    """The mean of ``values`` against the paper's mean, at 95 % (a two-sample z rule).

    Holds when ``|mean - paper| <= 1.96 sqrt(SE^2 + SE_paper^2)``, SE the standard error of the
    project's mean; ``SE_paper = paper_sd / sqrt(paper_n)``, or, where the paper gives no
    spread, taken equal to the project's SE.
    """

    def judge(x: dict[str, Any]) -> Verdict:
        s, interval = _interval(x["values"])
        se = _standard_error(s)
        se_paper = se if paper_sd is None or paper_n is None else paper_sd / math.sqrt(paper_n)
        tolerance = Z95 * math.hypot(se, se_paper)
        return Verdict(f"{s['mean']:.3f}", interval, abs(s["mean"] - paper) <= tolerance)

    return judge


def share_at_least(share: float) -> Callable[[dict[str, Any]], Verdict]:
    """``count`` of ``of`` at least ``share`` of them (and ``of > 0``)."""

    def judge(x: dict[str, Any]) -> Verdict:
        count, of = int(x["count"]), int(x["of"])
        return Verdict(f"{count} / {of}", "-", of > 0 and count >= share * of)

    return judge


def _gap_share(x: dict[str, Any]) -> Verdict:
    gaps = [float(g) for g in x["gaps"]]
    close = sum(abs(g) <= WITHIN for g in gaps)
    s, interval = _interval(gaps)
    value = f"{close} / {len(gaps)} within {WITHIN} (mean {s['mean']:+.3f})"
    return Verdict(value, interval, bool(gaps) and close >= 0.8 * len(gaps))


def _reach_kept(x: dict[str, Any]) -> Verdict:
    tables, share = int(x["tables"]), float(x["share"])
    if tables == 0 or math.isnan(share):
        return Verdict("no table reaches on the model", "-", False)
    return Verdict(f"{100 * share:.0f} % of games ({tables} tables)", "-", share >= 0.9)


def _ne_robots(x: dict[str, Any]) -> Verdict:
    robots, model = float(x["robots"]), float(x["model"])
    return Verdict(f"{robots:.3f} vs {model:.3f}", "-", abs(robots - model) <= 0.15)


@dataclass(frozen=True)
class Claim:
    """One of the paper's results, and how the project's measurement is judged against it."""

    key: str
    result: str
    """The paper's result, in words."""
    paper: str
    """The paper's figure."""
    rule: str
    """When it holds: the tolerance, as declared in docs/rules.md §5."""
    inputs: Callable[[dict[str, Any]], dict[str, Any]]
    """The plain numbers the check needs, from a reproduction's report."""
    judge: Callable[[dict[str, Any]], Verdict]
    """The check's arithmetic on those numbers."""

    def check(self, report: dict[str, Any]) -> dict[str, Any]:
        """The check's row: result, paper, value, interval, rule, holds."""
        verdict = self.judge(self.inputs(report))
        return {
            "key": self.key,
            "check": self.result,
            "paper": self.paper,
            "value": verdict.value,
            "interval": verdict.interval,
            "tolerance": self.rule,
            "holds": bool(verdict.holds),
        }


def _count_of(section: dict[str, Any], count: str, of: str) -> dict[str, Any]:
    """A share claim's measurement: ``count`` of ``of`` from one section of the report."""
    return {"count": section[count], "of": section[of]}


def _s2r(report: dict[str, Any], guard: str) -> dict[str, Any]:
    return report["sim_to_real"]["guards"][guard]


def _median_games(report: dict[str, Any], guard: str) -> list[float]:
    return list(_s2r(report, guard)["physics"]["median_table"]["payoffs"])


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "ne",
        "NE invader vs optimal guard, model, (5, 5) vs (5, 25)",
        "3.96",
        "within 0.05 of 3.96 (one game, no spread; the paper prints two decimals and does not "
        "say how its players steer)",
        lambda r: {"value": r["studies"]["optimal"]["ne_payoff"]},
        within_fixed(3.96, 0.05),
    ),
    Claim(
        "fql_optimal",
        "FQL vs optimal guard, final test payoff, mean of the trained tables",
        "4.43",
        "abs(mean - 4.43) <= 1.96 sqrt(2) SE, SE the standard error of the mean over the tables "
        "(the paper gives no spread for its mean: taken equal to ours)",
        lambda r: {"values": r["studies"]["optimal"]["final_payoffs"]},
        mean_like_paper(4.43, None, None),
    ),
    Claim(
        "reach_test",
        "reach test: the final tables from invader (7, 7) vs the optimal guard",
        "10 / 10 reach",
        "at least 90 % of the tables reach (one in ten may miss)",
        lambda r: _count_of(r["studies"]["optimal"]["reach_test"], "reached", "of"),
        share_at_least(0.9),
    ),
    Claim(
        "fql_irrational",
        "FQL vs irrational guard converges to reaching",
        "converges to reaching (<= 2)",
        "at least 90 % of the tables end training reaching (final test payoff <= 2)",
        lambda r: _count_of(r["studies"]["irrational"], "runs_reaching", "runs"),
        share_at_least(0.9),
    ),
    Claim(
        "lab_optimal",
        "a sim-trained table (the median one) on the robots vs optimal guard, its games",
        "4.7 +- 0.5 sd (10 games)",
        "abs(mean - 4.7) <= 1.96 sqrt(0.5^2 / 10 + sd^2 / n), sd and n our games' (the paper's "
        "spread over its 10 lab games)",
        lambda r: {"values": _median_games(r, "optimal")},
        mean_like_paper(4.7, 0.5, 10),
    ),
    Claim(
        "lab_irrational",
        "the median table on the robots vs irrational guard",
        "always reached (< 2)",
        "every game reached",
        lambda r: _count_of(_s2r(r, "irrational")["physics"]["median_table"], "reached", "games"),
        share_at_least(1.0),
    ),
    Claim(
        "online_optimal",
        "online from a zero table vs optimal guard on the robots, last 20 of 100 games",
        "3.82 +- 0.23 sd (one session)",
        "abs(mean - 3.82) <= 1.96 sqrt(0.23^2 / 20 + SE^2), SE the standard error over our "
        "sessions (the paper's spread over its last 20 games)",
        lambda r: {"values": [s["last_mean"] for s in r["online"]["robots-optimal"]["sessions"]]},
        mean_like_paper(3.82, 0.23, 20),
    ),
    Claim(
        "online_irrational",
        "online from a zero table vs irrational guard on the robots, 50 games",
        "> 10 reached in a row by the end",
        "at least half of the sessions end on more than 10 reached games in a row",
        lambda r: _count_of(
            r["online"]["robots-irrational"], "sessions_ending_on_a_streak_over_10", "replicates"
        ),
        share_at_least(0.5),
    ),
    Claim(
        "ne_robots",
        "the NE invader on the robots keeps its model payoff (vs optimal guard)",
        "(the lab's premise)",
        "the robots' mean within 0.15 of the model's payoff",
        lambda r: {
            "robots": r["sim_to_real"]["ne"]["optimal"]["physics"]["mean"],
            "model": r["studies"]["optimal"]["ne_payoff"],
        },
        _ne_robots,
    ),
    Claim(
        "gap",
        "each sim-trained table on the robots close to the model (vs optimal guard)",
        "+0.27 (4.43 -> 4.7)",
        f"at least 80 % of the tables within {WITHIN} (the paper's lab spread) of their model "
        "payoff, the model with the same start jitter",
        lambda r: {"gaps": _s2r(r, "optimal")["physics"]["gaps"]},
        _gap_share,
    ),
    Claim(
        "reach_kept",
        "tables that reach on the model reach on the robots (vs irrational guard)",
        "always reached",
        "at least 90 % of their games on the robots reached",
        lambda r: {
            "tables": _s2r(r, "irrational")["physics"]["reaching_tables"],
            "share": _s2r(r, "irrational")["physics"]["reach_kept"],
        },
        _reach_kept,
    ),
)
"""Every result of the paper the reproduction checks, in the paper's order, then the premises
of its lab experiments."""


def check_claims(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Every claim's row for ``report`` (a reproduction's report)."""
    return [claim.check(report) for claim in CLAIMS]
