"""The spread of a sample, said one way everywhere: the sample standard deviation.

Every "+- sd" this project prints is the sample standard deviation (``ddof = 1``, Bessel's
correction): the estimate of the spread of the draws the values came from. One value says
nothing about its spread: ``nan`` then, and no warning.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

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
