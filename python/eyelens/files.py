"""Reading input files and writing results so that a crash never leaves half a result.

Every reader turns a missing, unreadable or malformed file into a ParameterError naming it;
every writer stages its output beside the target and renames it into place.
"""
from __future__ import annotations

import os
import shutil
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


def commit_folder(stage: Path, target: Path):
    """Move a fully written folder ``stage`` to ``target`` by renames, replacing an old one."""
    if target.exists():
        old = target.with_name(f".old-{target.name}-{os.getpid()}")
        shutil.rmtree(old, ignore_errors=True)
        os.replace(target, old)
        os.replace(stage, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, target)


def json_default(o):
    """JSON for numpy scalars and arrays."""
    if hasattr(o, "item") and getattr(o, "ndim", 0) == 0:
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
