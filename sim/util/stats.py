"""Statements about random draws: the spread of a sample and the mean of replicates.

Every "+- sd" this project prints is the sample standard deviation (``ddof = 1``, Bessel's
correction): the estimate of the spread of the draws the values came from. One value says
nothing about its spread: ``nan`` then, and no warning.

A session, a training run or a physics game is a random draw; a claim about its level rests on
several independent replicates. :func:`mean_interval` gives their mean, standard deviation and
the Student-t 95 % confidence interval of the mean, the figures every table prints beside a
mean of replicates.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np


def sample_sd(values: Iterable[float] | np.ndarray, axis: int | None = None) -> float | np.ndarray:
    """Sample standard deviation (``ddof = 1``) of ``values``, along ``axis`` if given."""
    x = np.asarray(values if isinstance(values, np.ndarray) else list(values), dtype=np.float64)
    n = x.size if axis is None else x.shape[axis]
    if n < 2:
        shape = () if axis is None else np.delete(np.array(x.shape), axis)
        out = np.full(tuple(shape), math.nan)
        return float(out) if axis is None else out
    return float(x.std(ddof=1)) if axis is None else x.std(axis=axis, ddof=1)


def mean_interval(values: Iterable[float], confidence: float = 0.95) -> dict[str, Any]:
    """``n``, ``mean``, ``sd`` (``ddof = 1``) and the t interval ``ci_low``, ``ci_high``.

    ``half_width`` is the interval's half width. With fewer than two values the spread and
    the interval are ``None`` (JSON ``null``): one draw says nothing about its spread.
    """
    x = np.asarray(list(values), dtype=np.float64)
    n = int(x.size)
    mean = float(x.mean()) if n else math.nan
    if n < 2:
        none = dict.fromkeys(("sd", "half_width", "ci_low", "ci_high"))
        return {"n": n, "mean": mean, **none}
    sd = float(x.std(ddof=1))
    from scipy import stats  # here: importing scipy.stats takes longer than most commands

    half = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1) * sd / math.sqrt(n))
    return {
        "n": n,
        "mean": mean,
        "sd": sd,
        "half_width": half,
        "ci_low": mean - half,
        "ci_high": mean + half,
    }


def format_interval(summary: dict[str, Any], digits: int = 2) -> str:
    """``"4.77 +- 0.27 (n = 10)"``: the mean and the half width of its 95 % interval."""
    mean, half, n = summary["mean"], summary["half_width"], summary["n"]
    if half is None:
        return f"{mean:.{digits}f} (n = {n})"
    return f"{mean:.{digits}f} +- {half:.{digits}f} (n = {n})"


def compact_interval(summary: dict[str, Any], digits: int = 2, grouping: str = "") -> str:
    """``mean +- half_width (n=N)`` of a :func:`mean_interval` summary, as report tables print it.

    One draw has no interval: ``mean (n=1)``. ``grouping=","`` separates thousands.
    """
    spec = f"{grouping}.{digits}f"
    if summary["half_width"] is None:
        return f"{summary['mean']:{spec}} (n={summary['n']})"
    return f"{summary['mean']:{spec}} +- {summary['half_width']:{spec}} (n={summary['n']})"
