"""What produced a result: eyelens and the libraries under it, the machine, the time.

Recorded in every ``summary.json`` under ``provenance`` (see ``docs/outputs.md``), so that a
number found in a folder years later can be traced to the code that computed it.
"""
from __future__ import annotations

import datetime
import functools
import platform
import sys

from . import _version


@functools.lru_cache(maxsize=1)
def _static() -> dict:
    import numpy

    from . import _core
    # Without importing gmsh (tens of ms; a rigid eye never meshes) or importlib.metadata (~19 ms
    # on a cold start): the same reading of gmsh's dist-info name that keys the mesh cache.
    from .meshing.cache import _gmsh_version

    build = dict(_core.build_info())
    gmsh = _gmsh_version()
    return {**numbers_version(), "git_commit": build.pop("git_commit"), "git_dirty": build.pop("git_dirty"),
            **build, "gmsh": gmsh, "numpy": numpy.__version__, "python": platform.python_version(),
            "platform": platform.platform(), "machine": platform.machine(),
            "executable": sys.executable}


def numbers_version() -> dict:
    """What decides the numbers of a result: the eyelens version and its solver revision
    (:data:`eyelens._version.SOLVER_REVISION`, also :data:`eyelens.SOLVER_REVISION`). A resumed
    sweep recomputes cases of another. Read at each call, so a test may patch the leaf module."""
    return {"eyelens": _version.__version__, "solver_revision": _version.SOLVER_REVISION}


def record() -> dict:
    """The provenance of a result computed now (UTC time in ISO 8601)."""
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return {**_static(), "utc": now}
