"""Helpers shared by the input-bounds tests: guards against a hang or a runaway allocation, and
the check that a call is refused in one line naming what is wrong."""
import datetime
import errno
import json
import math
import os
import resource
import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from eyelens import cli, files, fit, meshing, pipeline, sweep
from eyelens.errors import ParameterError
from eyelens.geometry import eye
from eyelens.result import Result
from eyelens.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
BIG = "1" * 400  # an integer no float can hold
DEEP = 5000
# The mesh keys of issue 12 that once meshed for 400 s at 3 GB: refused before gmsh now.
THE_HANG = {"mesh.size": 0.0002, "mesh.surface_size": 0.0002, "mesh.interior_size": 0.001, "mesh.growth": 1.02}


@contextmanager
def no_hang(seconds=20):
    """Turn a hang (a read from a named pipe) into a test failure."""
    def fail(*_):
        raise AssertionError(f"still running after {seconds} s")
    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@contextmanager
def bounded_memory(extra=2 << 30):
    """Cap this process's address space for a moment: an unbounded read of /dev/zero must end
    as a MemoryError (a failed test), not as the OOM killer's victim."""
    with open("/proc/self/status") as f:
        size = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (size + extra, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def refused(fn, *fragments) -> str:
    with no_hang(), pytest.raises(ParameterError) as e:
        fn()
    msg = str(e.value)
    assert "\n" not in msg, msg
    for f in fragments:
        assert f in msg, (f, msg)
    return msg


