"""Errors and the range checks that produce them.

Every check names the parameter (as a scene key), its value and the allowed range, so the
command line can print one line and stop.
"""
from __future__ import annotations

import math

import numpy as np

SHOW_CHARS = 60  # a value longer than this is shortened in messages (a 400-digit integer, a long list)


class EyelensError(Exception):
    """Base class for eyelens errors that the command line reports as one line."""


class ParameterError(EyelensError, ValueError):
    """An input parameter is of the wrong type, out of range, or inconsistent with another."""


class SolverError(EyelensError, RuntimeError):
    """A solver stopped without a trustworthy answer; the message says why."""


def plain(value):
    """NumPy booleans, numbers and strings (scalars or 0-d arrays) as Python values, arrays as
    lists: what a notebook passes is then checked like what TOML gives. Other NumPy values
    (datetime64, object arrays' items) stay as they are, to be refused by type."""
    if isinstance(value, np.ndarray):
        return plain(value[()]) if value.ndim == 0 else value.tolist()
    if isinstance(value, (np.bool_, np.integer, np.floating, np.str_)):
        return value.item()
    return value


def show(value) -> str:
    """repr(value), shortened so that a message stays one readable line."""
    r = repr(value)
    return r if len(r) <= SHOW_CHARS else f"{r[:SHOW_CHARS - 20]}...{r[-10:]} ({len(r)} characters)"


def check_number(name: str, value) -> float:
    value = plain(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {show(value)}: expected a number, got {type(value).__name__}")
    try:
        v = float(value)
    except OverflowError:  # an integer with hundreds of digits
        raise ParameterError(f"{name} = {show(value)}: too large for a floating-point number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {show(value)}: must be a finite number")
    return v + 0.0  # -0.0 becomes 0.0: one spelling of zero in scenes, JSON and case ids


def check_range(name: str, value, lo: float, hi: float, *, lo_open: bool = False,
                hi_open: bool = False, lo_name: str | None = None, hi_name: str | None = None) -> float:
    """Return float(value) if lo <= value <= hi (open ends as asked), else raise ParameterError."""
    value = plain(value)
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
        raise ParameterError(f"{name} = {show(value)}: {allowed}")
    return v
