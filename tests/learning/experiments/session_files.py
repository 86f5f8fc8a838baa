"""Helpers the online-session tests share: interrupting a session, and its logs without the
wall clock (imported by the test modules of this folder)."""

import csv


class Interrupt(Exception):
    """Raised from a session's progress callback to stop it mid-way."""


def interrupt_after(n):
    """A progress callback that interrupts the session once ``n`` games are done."""

    def progress(done, total, running):
        if done == n:
            raise Interrupt

    return progress


def without_wall(path):
    """Rows of games.csv with the wall-clock columns dropped."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    keep = [i for i, name in enumerate(rows[0]) if not name.startswith("wall")]
    return [[row[i] for i in keep] for row in rows]
