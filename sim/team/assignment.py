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

from sim.util.jit import register_jitable

# Rows of the workspace arrays, indexed in place (no row views are made).
_U, _V, _COST = 0, 1, 2
"""Float rows: row potentials, column potentials, shortest path cost to each column."""
_PATH, _ROW_OF, _LEFT, _ROW_SEEN, _COL_SEEN, _COL_OF = 0, 1, 2, 3, 4, 5
"""Int rows: the path's previous row, the row of each column (-1 free), the columns left to
scan, the rows and columns the path has reached, the column of each row."""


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
    in the workspace (read it with :func:`assigned_column`). Returns ``False`` if the matrix has no
    feasible assignment (``rows > cols``), ``True`` otherwise. Values are unitless here: the
    team game passes payoffs [units].
    """
    if rows > cols:
        return False
    f = ws.floats
    k = ws.ints
    for r in range(rows):
        f[_U, r] = 0.0
        k[_COL_OF, r] = -1
    for j in range(cols):
        f[_V, j] = 0.0
        k[_PATH, j] = -1
        k[_ROW_OF, j] = -1
    for cur in range(rows):
        # Shortest augmenting path from row ``cur`` on the reduced costs (cost = -w).
        min_val = 0.0
        n_left = cols
        for it in range(cols):
            # Reverse order: a constant matrix gives the identity (as scipy does).
            k[_LEFT, it] = cols - it - 1
        for r in range(rows):
            k[_ROW_SEEN, r] = 0
        for j in range(cols):
            k[_COL_SEEN, j] = 0
            f[_COST, j] = math.inf
        i = cur
        sink = -1
        while sink == -1:
            index = -1
            lowest = math.inf
            k[_ROW_SEEN, i] = 1
            for it in range(n_left):
                j = k[_LEFT, it]
                reduced = min_val + (-w[i, j]) - f[_U, i] - f[_V, j]
                if reduced < f[_COST, j]:
                    k[_PATH, j] = i
                    f[_COST, j] = reduced
                # Among equal costs prefer a free column: it ends the path.
                if f[_COST, j] < lowest or (f[_COST, j] == lowest and k[_ROW_OF, j] == -1):
                    lowest = f[_COST, j]
                    index = it
            min_val = lowest
            if min_val == math.inf:
                return False
            j = k[_LEFT, index]
            if k[_ROW_OF, j] == -1:
                sink = j
            else:
                i = k[_ROW_OF, j]
            k[_COL_SEEN, j] = 1
            n_left -= 1
            k[_LEFT, index] = k[_LEFT, n_left]
        # Update the potentials.
        f[_U, cur] += min_val
        for r in range(rows):
            if k[_ROW_SEEN, r] == 1 and r != cur:
                f[_U, r] += min_val - f[_COST, k[_COL_OF, r]]
        for j in range(cols):
            if k[_COL_SEEN, j] == 1:
                f[_V, j] -= min_val - f[_COST, j]
        # Augment along the path back to row ``cur``.
        j = sink
        while True:
            i = k[_PATH, j]
            k[_ROW_OF, j] = i
            previous = k[_COL_OF, i]
            k[_COL_OF, i] = j
            j = previous
            if i == cur:
                break
    return True


@register_jitable
def assigned_column(ws: AssignmentWorkspace, row: int) -> int:
    """The column :func:`solve_assignment` gave ``row``."""
    return ws.ints[_COL_OF, row]
