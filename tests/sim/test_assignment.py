"""The assignment solver against scipy's linear_sum_assignment (maximise), plain and compiled."""

import itertools

import numpy as np
import pytest
from numba import njit
from scipy.optimize import linear_sum_assignment

from sim.team.assignment import new_assignment_workspace, solve_assignment

MAX_COLS = 64


@njit(cache=False)
def _solve_compiled(w, rows, cols, ws):
    return solve_assignment(w, rows, cols, ws)


def _ours(w, compiled):
    rows, cols = w.shape
    ws = new_assignment_workspace(MAX_COLS)
    buf = np.zeros((8, MAX_COLS))
    buf[:rows, :cols] = w
    ok = (_solve_compiled if compiled else solve_assignment)(buf, rows, cols, ws)
    assert ok
    return ws.ints[5, :rows].copy()


def _scipy(w):
    r, c = linear_sum_assignment(w, maximize=True)
    assert np.array_equal(r, np.arange(w.shape[0]))
    return c


def _matrices(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        rows = int(rng.integers(1, 9))
        cols = int(rng.integers(rows, 65))
        kind = rng.integers(4)
        if kind == 0:  # continuous values: a unique optimum
            w = rng.normal(size=(rows, cols)) * 5.0
        elif kind == 1:  # small integers: many ties
            w = rng.integers(0, 3, size=(rows, cols)).astype(float)
        elif kind == 2:  # rows of zeros among values
            w = rng.uniform(0.0, 10.0, size=(rows, cols))
            w[rng.random(rows) < 0.5] = 0.0
        else:  # the team game's form: V (zeros where the invader reaches first) minus 1e-6 d
            v = np.where(rng.random((rows, cols)) < 0.4, 0.0, rng.uniform(2.0, 12.0, (rows, cols)))
            w = v - 1e-6 * rng.uniform(2.0, 40.0, size=(rows, cols))
        yield w


@pytest.mark.parametrize("compiled", [False, True])
def test_the_same_assignment_as_scipy_on_random_matrices(compiled):
    count = 300 if compiled else 120
    for w in _matrices(11 if compiled else 12, count):
        ours, theirs = _ours(w, compiled), _scipy(w)
        # Same total always; on these matrices (ties included) the very same columns too.
        assert w[np.arange(len(ours)), ours].sum() == pytest.approx(
            w[np.arange(len(theirs)), theirs].sum(), abs=1e-12
        )
        assert np.array_equal(ours, theirs), w
        assert len(set(ours.tolist())) == len(ours)


@pytest.mark.parametrize("shape", [(1, 1), (1, 5), (3, 3), (8, 8), (8, 16), (8, 64)])
def test_every_size_from_1x1_to_8x64(shape):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    for _ in range(5):
        w = rng.uniform(-3.0, 3.0, size=shape)
        assert np.array_equal(_ours(w, True), _scipy(w))


def test_brute_force_optimum_on_small_matrices():
    rng = np.random.default_rng(5)
    for _ in range(50):
        rows = int(rng.integers(1, 4))
        cols = int(rng.integers(rows, 6))
        w = rng.normal(size=(rows, cols))
        best = max(
            itertools.permutations(range(cols), rows),
            key=lambda cs: sum(w[r, c] for r, c in enumerate(cs)),
        )
        assert tuple(_ours(w, False)) == best


def test_distance_term_hands_a_zero_row_tie_to_the_nearest():
    # Columns: invader 0 twice (it reaches first against both guards, V = 0), invader 1 once,
    # valued 6 by both guards: the values tie, the 1e-6 distance term gives invader 1 to the
    # guard nearer it (guard 1, 4 away against 10) and invader 0 to guard 0.
    column_invader = np.array([0, 0, 1])
    d = np.array([[3.0, 3.0, 10.0], [5.0, 5.0, 4.0]])
    v = np.array([[0.0, 0.0, 6.0], [0.0, 0.0, 6.0]])
    w = v - 1e-6 * d
    ours = _ours(w, False)
    assert np.array_equal(ours, _scipy(w))
    assert list(column_invader[ours]) == [0, 1]
    # Without the term the solvers may hand invader 1 to either guard: it is a real tie.
    assert w[0, 2] < w[1, 2] and v[0, 2] == v[1, 2]


def test_more_rows_than_columns_is_refused():
    ws = new_assignment_workspace(4)
    assert not solve_assignment(np.zeros((3, 2)), 3, 2, ws)
