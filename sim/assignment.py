"""An exact rectangular assignment solver, shared by the plain and the compiled team loops.

:func:`solve_assignment` maximises ``sum_r W[r, col4row[r]]`` over the one-to-one assignments
of the ``rows`` rows to distinct columns of a ``rows x cols`` matrix, ``rows <= cols``. It is
the shortest-augmenting-path method of Jonker and Volgenant in the form of Crouse (2016), the
one ``scipy.optimize.linear_sum_assignment`` implements, step for step (the same scan order and
the same tie rules), so the two pick the same assignment; tests compare them on random
matrices with ties.

It is ``register_jitable`` and allocates nothing: the caller passes a workspace
(:func:`new_assignment_workspace`), so the compiled game loop can call it every control step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable


class AssignmentWorkspace(NamedTuple):
    """Scratch arrays of :func:`solve_assignment` for up to ``max_cols`` columns."""

    floats: np.ndarray
    """``float64[3, max_cols]``: row potentials ``u``, column potentials ``v``, path costs."""
    ints: np.ndarray
    """``int64[6, max_cols]``: path, row of each column, columns left, row and column marks,
    column of each row."""


def new_assignment_workspace(max_cols: int) -> AssignmentWorkspace:
    """A workspace for matrices of at most ``max_cols`` columns (and as many rows)."""
    return AssignmentWorkspace(np.zeros((3, max_cols)), np.zeros((6, max_cols), dtype=np.int64))


@register_jitable
def solve_assignment(w: np.ndarray, rows: int, cols: int, ws: AssignmentWorkspace) -> bool:
    """Maximise the total of ``w[:rows, :cols]`` over assignments of rows to distinct columns.

    ``rows <= cols`` (every row gets a column); ``w`` finite. The column of row ``r`` is left
    in ``ws.ints[5, r]`` (:func:`assigned_column`). Returns ``False`` if the matrix has no
    feasible assignment (``rows > cols``), ``True`` otherwise. Values are unitless here: the
    team game passes payoffs [units].
    """
    if rows > cols:
        return False
    u = ws.floats[0]
    v = ws.floats[1]
    spc = ws.floats[2]
    path = ws.ints[0]
    row4col = ws.ints[1]
    remaining = ws.ints[2]
    sr = ws.ints[3]
    sc = ws.ints[4]
    col4row = ws.ints[5]
    for r in range(rows):
        u[r] = 0.0
        col4row[r] = -1
    for j in range(cols):
        v[j] = 0.0
        path[j] = -1
        row4col[j] = -1
    for cur in range(rows):
        # Shortest augmenting path from row ``cur`` on the reduced costs (cost = -w).
        min_val = 0.0
        n_left = cols
        for it in range(cols):
            # Reverse order: a constant matrix gives the identity (as scipy does).
            remaining[it] = cols - it - 1
        for r in range(rows):
            sr[r] = 0
        for j in range(cols):
            sc[j] = 0
            spc[j] = math.inf
        i = cur
        sink = -1
        while sink == -1:
            index = -1
            lowest = math.inf
            sr[i] = 1
            for it in range(n_left):
                j = remaining[it]
                reduced = min_val + (-w[i, j]) - u[i] - v[j]
                if reduced < spc[j]:
                    path[j] = i
                    spc[j] = reduced
                # Among equal costs prefer a free column: it ends the path.
                if spc[j] < lowest or (spc[j] == lowest and row4col[j] == -1):
                    lowest = spc[j]
                    index = it
            min_val = lowest
            if min_val == math.inf:
                return False
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            sc[j] = 1
            n_left -= 1
            remaining[index] = remaining[n_left]
        # Update the potentials.
        u[cur] += min_val
        for r in range(rows):
            if sr[r] == 1 and r != cur:
                u[r] += min_val - spc[col4row[r]]
        for j in range(cols):
            if sc[j] == 1:
                v[j] -= min_val - spc[j]
        # Augment along the path back to row ``cur``.
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            previous = col4row[i]
            col4row[i] = j
            j = previous
            if i == cur:
                break
    return True


@register_jitable
def assigned_column(ws: AssignmentWorkspace, row: int) -> int:
    """The column :func:`solve_assignment` gave ``row``."""
    return ws.ints[5, row]
