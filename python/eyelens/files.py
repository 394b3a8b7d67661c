"""Reading input files; the JSON encoder of everything eyelens writes.

Every reader turns a missing, unreadable or malformed file into a ParameterError naming it.
Output folders are committed by :mod:`eyelens.folders`.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from .errors import ParameterError


def read_toml(path, what: str) -> dict:
    """Parse a TOML file; ``what`` names it in errors (e.g. "scene file", "--lenses")."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ParameterError(f"{what} {str(p)!r} does not exist") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{what} {str(p)!r} is not UTF-8 text: {e.reason} at byte {e.start}") from None
    except OSError as e:  # a directory, no permission, ...
        raise ParameterError(f"{what} {str(p)!r} cannot be read: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{what} {str(p)!r} is not valid TOML: {e}") from None


def json_default(o):
    """JSON for numpy scalars and arrays."""
    if hasattr(o, "item") and getattr(o, "ndim", 0) == 0:
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
