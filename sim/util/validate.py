"""Checking settings, in one place: every error names the field and the allowed values.

The library, the command line, the environments and the study files all check their input
with these functions, so the same mistake reads the same everywhere: ``name: must be one of
a, b, got 'c'``, ``name: must be an integer in [1, 100], got 2.5``, ``name: must lie in
[0, 10], got 11.0``, ``unknown key x (did you mean y?)``. The ``*_error`` forms return the
message (or ``None``) for callers that prefix it with a file or a table; the ``check_*`` forms
raise :class:`ConfigError`.

The differences between two stored configurations (:func:`difference_lines`) are worded here
too: a resumed run that was started with other settings says which ones.
"""

from __future__ import annotations

import difflib
import importlib
import math
from collections.abc import Iterable, Mapping, Sequence
from types import ModuleType
from typing import Any


class ConfigError(ValueError):
    """A configuration value is out of its allowed range; the message names the field."""


def is_number(value: object) -> bool:
    """``value`` is a finite int or float (not a bool): what a numeric setting accepts."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_integer(value: object) -> bool:
    """``value`` is an int and not a bool."""
    return isinstance(value, int) and not isinstance(value, bool)


# -- messages ---------------------------------------------------------------------------------


def number_error(
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
) -> str | None:
    """Why ``value`` is not a finite number in ``[low, high]`` (``(low, high]``), or ``None``.

    A missing bound is open-ended: ``low`` alone reads ``must be a finite number >= low``.
    """
    if not is_number(value):
        return f"must be a number, got {value!r}"
    below = low is not None and (value <= low if low_open else value < low)
    above = high is not None and value > high
    if not (below or above):
        return None
    if high is None:
        return f"must be a finite number {'>' if low_open else '>='} {low:g}, got {value!r}"
    bracket = "(" if low_open else "["
    return f"must lie in {bracket}{low:g}, {high:g}], got {value!r}"


def integer_error(value: Any, low: int, high: int | None = None) -> str | None:
    """Why ``value`` is not an integer in ``[low, high]`` (``>= low`` without ``high``)."""
    if is_integer(value) and low <= value and (high is None or value <= high):
        return None
    if high is not None:
        return f"must be an integer in [{low}, {high}], got {value!r}"
    what = "a positive integer" if low == 1 else f"an integer >= {low}"
    return f"must be {what}, got {value!r}"


def choice_error(value: Any, allowed: Iterable[str]) -> str | None:
    """Why ``value`` is not one of ``allowed``, or ``None``."""
    allowed = tuple(allowed)
    if isinstance(value, str) and value in allowed:
        return None
    return f"must be one of {', '.join(allowed)}, got {value!r}"


def closest(name: str, allowed: Iterable[str]) -> str | None:
    """The entry of ``allowed`` closest to a misspelled ``name``, or ``None``.

    difflib's ratio of at least 0.6: the "did you mean" of study files and of the command
    line's options.
    """
    close = difflib.get_close_matches(str(name), list(allowed), n=1)
    return close[0] if close else None


def unknown_keys_error(keys: Iterable[str], allowed: Iterable[str], path: str = "") -> str | None:
    """``unknown key PATHk (did you mean PATHm?); allowed: ...`` for keys not in ``allowed``.

    ``path`` (e.g. ``"base."``) is put before every key named.
    """
    allowed = list(allowed)
    unknown = [k for k in keys if k not in allowed]
    if not unknown:
        return None
    parts = []
    for key in unknown:
        close = closest(key, allowed)
        parts.append(f"{path}{key}" + (f" (did you mean {path}{close}?)" if close else ""))
    return (
        f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(parts)}; "
        f"allowed: {', '.join(path + a for a in allowed)}"
    )


# -- raising forms ----------------------------------------------------------------------------


def _raise(name: str, error: str | None) -> None:
    if error is not None:
        raise ConfigError(f"{name}: {error}")


def check_number(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
) -> float:
    """``value`` if it is a finite number within the bounds (see :func:`number_error`)."""
    _raise(name, number_error(value, low, high, low_open=low_open))
    return value


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` if it is an integer in ``[low, high]`` (see :func:`integer_error`)."""
    _raise(name, integer_error(value, low, high))
    return value


def check_choice(name: str, value: Any, allowed: Iterable[str]) -> str:
    """``value`` if it is one of ``allowed``."""
    _raise(name, choice_error(value, allowed))
    return value


def check_keys(where: str, data: Any, allowed: Iterable[str], path: str = "") -> dict:
    """``data`` if it is a mapping whose keys are all in ``allowed``; ``where`` leads the error."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: must be a table of settings, got {data!r}")
    _raise(where, unknown_keys_error(data, allowed, path))
    return dict(data)


def parse_pose(name: str, value: Any) -> tuple[float, ...]:
    """``(x, y)`` or ``(x, y, phi)`` as finite floats; a string may be ``"x,y[,phi]"``."""
    if isinstance(value, str):
        value = value.split(",")
    try:
        values = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: must be (x, y) or (x, y, phi), got {value!r}") from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{name}: must be 2 or 3 finite numbers, got {value!r}")
    return values


# -- differences between two configurations ---------------------------------------------------

MISSING = object()
"""Stands for a key one side of :func:`config_differences` does not have."""


def config_differences(stored: Any, requested: Any) -> list[tuple[tuple[str, ...], Any, Any]]:
    """The leaves where two JSON-ready configs differ: ``(key path, stored, requested)``.

    Keys are visited in first-seen order; a key only one side has gives :data:`MISSING` on
    the other. Callers word the differences for their users.
    """
    out: list[tuple[tuple[str, ...], Any, Any]] = []

    def walk(a: Any, b: Any, path: tuple[str, ...]) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for key in dict.fromkeys([*a, *b]):
                walk(a.get(key, MISSING), b.get(key, MISSING), (*path, str(key)))
        elif a is MISSING or b is MISSING or a != b:
            out.append((path, a, b))

    walk(stored, requested, ())
    return out


def difference_lines(
    stored: Any,
    requested: Any,
    what: str = "settings",
    *,
    sides: tuple[str, str] = ("stored", "new"),
    changed: str = "{a!r} -> {b!r}",
    by_key: bool = False,
) -> list[str]:
    """:func:`config_differences` in words: ``key.path: stored -> requested`` per leaf.

    A key only one side has is ``only in the new WHAT`` or ``only in the stored WHAT``;
    ``sides`` renames the two sides, ``changed`` words a changed value (``{a}`` stored,
    ``{b}`` requested), ``by_key`` sorts the lines by key path.
    """
    found = config_differences(stored, requested)
    lines = []
    for path, a, b in sorted(found, key=lambda d: d[0]) if by_key else found:
        name = ".".join(path)
        if a is MISSING or b is MISSING:
            side = sides[1] if a is MISSING else sides[0]
            lines.append(f"{name}: only in the {side}" + (f" {what}" if what else ""))
        else:
            lines.append(f"{name}: " + changed.format(a=a, b=b))
    return lines


def brief_differences(lines: Sequence[str], most: int = 4) -> str:
    """The first ``most`` of :func:`difference_lines`, joined for a one-line message."""
    return "; ".join(lines[:most]) + ("; ..." if len(lines) > most else "")


def optional_module(name: str, needed_by: str, extra: str) -> ModuleType:
    """Import the optional dependency ``name``, or say which extra installs it."""
    try:
        return importlib.import_module(name)
    except ImportError as err:
        raise ImportError(
            f"{needed_by} needs the optional dependency {name.split('.')[0]}: "
            f"pip install .[{extra}]"
        ) from err
