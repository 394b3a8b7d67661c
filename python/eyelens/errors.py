"""Errors and the range checks that produce them.

Every check names the parameter (as a scene key), its value and the allowed range, so the
command line can print one line and stop.
"""
from __future__ import annotations

import math


class EyelensError(Exception):
    """Base class for eyelens errors that the command line reports as one line."""


class ParameterError(EyelensError, ValueError):
    """An input parameter is of the wrong type, out of range, or inconsistent with another."""


class SolverError(EyelensError, RuntimeError):
    """A solver stopped without a trustworthy answer; the message says why."""


def check_number(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {value!r}: expected a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r}: must be a finite number")
    return v


def check_range(name: str, value, lo: float, hi: float, *, lo_open: bool = False,
                hi_open: bool = False, lo_name: str | None = None, hi_name: str | None = None) -> float:
    """Return float(value) if lo <= value <= hi (open ends as asked), else raise ParameterError."""
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    lo_s = f"{lo_name} = {lo:g}" if lo_name else f"{lo:g}"
    hi_s = f"{hi_name} = {hi:g}" if hi_name else f"{hi:g}"
    allowed = f"allowed range is {lb}{lo_s}, {hi_s}{rb}"
    try:
        v = check_number(name, value)
    except ParameterError as e:  # wrong type or not finite: say what would have been accepted
        raise ParameterError(f"{e}; {allowed}") from None
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        raise ParameterError(f"{name} = {value!r}: {allowed}")
    return v
