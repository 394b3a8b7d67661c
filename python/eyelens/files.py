"""Reading input files; the JSON encoder of everything eyelens writes.

Every reader turns a missing, unreadable, irregular (a directory, a device, a named pipe),
oversized or malformed file into a ParameterError naming it. Output folders are committed by
:mod:`eyelens.folders`.
"""
from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path

from .errors import ParameterError


# Input files are small (the largest shipped one is 2.3 kB; a tabulated profile of 10^5
# samples is ~2 MB): a larger file is a mistake, not a scene, and reading it must not take the
# machine's memory. Only regular files are read, so /dev/zero or a named pipe cannot make a
# reader run or wait without end.
MAX_TOML_BYTES = 16 * 2**20
# Scene keys nest 3 deep (lens.thickness.r = [...]), sweep files 6 ([[zip]] lens.thickness.tau =
# {linspace = [...]}); tomllib and every reader after it recurse, so nesting is bounded before
# anything walks it.
MAX_DEPTH = 16

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def read_toml(path, what: str) -> dict:
    """Parse a TOML file; ``what`` names it in errors (e.g. "scene file", "--lenses")."""
    try:
        p = Path(path)
    except TypeError:
        raise ParameterError(f"{what} = {path!r}: expected a file path, got {type(path).__name__}") from None
    name = f"{what} {str(p)!r}"
    text = _read_text(p, name)
    try:
        return loads(text, name)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{name} is not valid TOML: {e}") from None


def loads(text: str, name: str) -> dict:
    """tomllib.loads with nesting bounded (MAX_DEPTH); ``name`` starts the error messages.
    A TOMLDecodeError is left to the caller (--set takes such a value as a string)."""
    try:
        data = tomllib.loads(text)
    except RecursionError:  # tomllib recurses into arrays and inline tables
        raise ParameterError(f"{name}: nested too deeply to parse; at most {MAX_DEPTH} levels of tables "
                             "and arrays are allowed") from None
    check_depth(data, name)
    return data


def check_depth(data, name: str, limit: int = MAX_DEPTH):
    """Refuse tables and arrays nested deeper than ``limit``, naming the key path (iteratively:
    the data may be nested thousands of levels)."""
    stack = [("", data, 0)]
    while stack:
        path, v, depth = stack.pop()
        if depth > limit:
            shown = path if len(path) <= 60 else path[:60] + "..."
            raise ParameterError(f"{name}: {shown} is nested {depth} levels deep (or more); at most {limit} "
                                 "levels of tables and arrays are allowed")
        if isinstance(v, dict):
            stack.extend((f"{path}.{k}" if path else str(k), x, depth + 1) for k, x in v.items())
        elif isinstance(v, list):
            stack.extend((f"{path}[{i}]", x, depth + 1) for i, x in enumerate(v) if isinstance(x, (dict, list)))


def _read_text(p: Path, name: str) -> str:
    """The UTF-8 text of a regular file of at most MAX_TOML_BYTES."""
    try:
        st = os.stat(p)
        _check_regular(st, name)
        # O_NONBLOCK: should p become a named pipe after the stat, opening it does not wait.
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as f:
            st = os.fstat(f.fileno())
            _check_regular(st, name)
            data = _read_bounded(f, st.st_size)
    except ParameterError:
        raise
    except FileNotFoundError:
        raise ParameterError(f"{name} does not exist") from None
    except ValueError:  # os.stat: "embedded null byte"
        raise ParameterError(f"{name}: a file name cannot contain a NUL byte") from None
    except OSError as e:  # no permission, a symlink loop, ...
        raise ParameterError(f"{name} cannot be read: {e.strerror or e}") from None
    if len(data) > MAX_TOML_BYTES:
        raise ParameterError(f"{name} is larger than {_size(MAX_TOML_BYTES)}, the limit for input files")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ParameterError(f"{name} is not UTF-8 text: {e.reason} at byte {e.start}") from None


def _read_bounded(f, size_hint: int) -> bytes:
    """At most MAX_TOML_BYTES + 1 bytes, in chunks: bounded even where stat says 0 bytes (/proc),
    and never a buffer of the whole limit for a small file."""
    chunks, n = [], 0
    step = min(max(size_hint, 0) + 1, MAX_TOML_BYTES + 1)
    while n <= MAX_TOML_BYTES:
        b = f.read(min(step, MAX_TOML_BYTES + 1 - n))
        if not b:
            break
        chunks.append(b)
        n += len(b)
        step = 1 << 20
    return b"".join(chunks)


def _check_regular(st: os.stat_result, name: str):
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a file")
        raise ParameterError(f"{name} cannot be read: not a regular file ({kind}); give a TOML file")
    if st.st_size > MAX_TOML_BYTES:
        raise ParameterError(f"{name} is larger than {_size(MAX_TOML_BYTES)} ({st.st_size} bytes), "
                             "the limit for input files")


def _size(n: int) -> str:
    return f"{n // 2**20} MiB" if n >= 2**20 and n % 2**20 == 0 else f"{n} bytes"


def json_default(o):
    """JSON for numpy scalars and arrays."""
    if hasattr(o, "item") and getattr(o, "ndim", 0) == 0:
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
