"""Small validators shared by every module: each raises :class:`InputError` with a message that
names the parameter, its value, its unit, the allowed range and where the value came from."""

from __future__ import annotations

import math
from typing import Any

from .errors import InputError


def _where(source: str | None) -> str:
    return f" (from {source})" if source else ""


def check_number(
    name: str,
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    source: str | None = None,
    integer: bool = False,
) -> float:
    """Return ``value`` as a float (or int) after checking it is finite and inside the range.

    >>> check_number("diameter_m", 0.1, lo=0.0, lo_open=True, unit="m")
    0.1
    """
    u = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(
            f"{name} = {value!r}{_where(source)} is not a number; give a "
            f"{'whole number' if integer else 'number'}{' in ' + unit if unit else ''}."
        )
    if integer and float(value) != int(value):
        raise InputError(f"{name} = {value!r}{_where(source)} must be a whole number.")
    v = int(value) if integer else float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} = {value!r}{_where(source)} must be finite.")
    bad = (
        (lo is not None and (v <= lo if lo_open else v < lo))
        or (hi is not None and (v >= hi if hi_open else v > hi))
    )
    if bad:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise InputError(
            f"{name} = {value!r}{u}{_where(source)} is outside the allowed range "
            f"{left}{lo_s}, {hi_s}{right}{u}."
        )
    return v


def check_positive(name: str, value: Any, *, unit: str = "", source: str | None = None) -> float:
    """A finite number > 0."""
    return check_number(name, value, lo=0.0, lo_open=True, unit=unit, source=source)


def check_choice(name: str, value: Any, choices: list[str] | tuple[str, ...], *,
                 source: str | None = None) -> str:
    """One of a fixed set of strings."""
    if value not in choices:
        raise InputError(
            f"{name} = {value!r}{_where(source)} is not one of: {', '.join(map(str, choices))}."
        )
    return value
