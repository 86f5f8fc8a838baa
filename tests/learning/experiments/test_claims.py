"""The paper's claims as checks: each check's arithmetic on results that must pass or fail."""

import math
import re
from pathlib import Path

import pytest

from learning.experiments.paper.claims import CLAIMS, Z95

BY_KEY = {c.key: c for c in CLAIMS}
RULES = Path(__file__).resolve().parents[3] / "docs" / "rules.md"

# For every claim: inputs that must hold, inputs that must not.
CASES = {
    "ne": ({"value": 3.976}, {"value": 4.02}),
    # 10 tables at sd 0.4: SE 0.126, tolerance 1.96 sqrt(2) SE = 0.35.
    "fql_optimal": (
        {"values": [4.43 + 0.2 + 0.4 * d for d in (-1, 1) * 5]},
        {"values": [4.43 + 0.45 + 0.4 * d for d in (-1, 1) * 5]},
    ),
    "reach_test": ({"count": 9, "of": 10}, {"count": 8, "of": 10}),
    "fql_irrational": ({"count": 10, "of": 10}, {"count": 6, "of": 10}),
    # 10 games at sd 0.08: tolerance 1.96 sqrt(0.025 + 0.00064) = 0.314.
    "lab_optimal": (
        {"values": [4.40 + 0.08 * d for d in (-1, 1) * 5]},
        {"values": [4.37 + 0.08 * d for d in (-1, 1) * 5]},
    ),
    "lab_irrational": ({"count": 10, "of": 10}, {"count": 9, "of": 10}),
    "online_optimal": (
        {"values": [3.9, 4.0, 3.8, 3.85, 3.95]},
        {"values": [4.1, 4.15, 4.12, 4.09, 4.16]},
    ),
    "online_irrational": ({"count": 3, "of": 5}, {"count": 2, "of": 5}),
    "ne_robots": ({"robots": 4.10, "model": 3.976}, {"robots": 4.14, "model": 3.976}),
    "gap": ({"gaps": [0.1] * 8 + [0.9, -0.7]}, {"gaps": [0.1] * 7 + [0.9, -0.7, 0.6]}),
    "reach_kept": ({"tables": 6, "share": 0.95}, {"tables": 6, "share": 0.85}),
}


def test_every_claim_has_a_case():
    assert set(CASES) == set(BY_KEY)


@pytest.mark.parametrize("key", sorted(CASES))
def test_a_claim_holds_on_a_passing_result_and_fails_on_a_failing_one(key):
    good, bad = CASES[key]
    assert BY_KEY[key].judge(good).holds is True
    assert BY_KEY[key].judge(bad).holds is False


def test_the_boundaries_are_the_declared_ones():
    fql = BY_KEY["fql_optimal"].judge
    values = [4.43 + 0.4 * d for d in (-1, 1) * 5]
    se = 0.4 * math.sqrt(10 / 9) / math.sqrt(10)
    tol = Z95 * math.sqrt(2) * se
    assert fql({"values": [v + tol - 1e-9 for v in values]}).holds
    assert not fql({"values": [v + tol + 1e-9 for v in values]}).holds
    online = BY_KEY["online_optimal"].judge
    assert not online({"values": [3.82 + Z95 * 0.23 / math.sqrt(20) + 1e-6]}).holds
    assert online({"values": [3.82 + Z95 * 0.23 / math.sqrt(20) - 1e-6]}).holds
    assert not BY_KEY["reach_kept"].judge({"tables": 0, "share": math.nan}).holds


def test_each_tolerance_is_the_one_declared_in_the_rules():
    text = re.sub(r"\s+", " ", RULES.read_text())
    for claim in CLAIMS:
        assert claim.rule in text, claim.key
        assert claim.paper in text, claim.key
