"""Helpers shared by the sweep tests: ``fake_case``, a cheap stand-in for :func:`eyelens.solve`
(smooth functions of the swept keys, optional sleep and marker files; module-level, so spawned
workers import it), and small builders of sweeps and sweep files."""
from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

import eyelens
from eyelens import folders
from eyelens.errors import ParameterError, SolverError
from eyelens.result import Result
from eyelens.scene import Scene
from eyelens.sweep import (Sweep, cache_key, case_id, load_output, load_sweep, plan, read_table,
                           run_sweep, sweep_from_dict)

ROOT = Path(__file__).resolve().parents[1]
FAIL_E = 0.777  # fake_case raises for this lens modulus
CRASH_E = 0.666  # fake_case kills its worker process for this one


def fake_case(scene: Scene) -> Result:
    """Summary numbers that are simple functions of lens.E and tau; a marker file per call."""
    markers = os.environ.get("EYELENS_TEST_MARKERS")
    E, tau = scene["lens.E"], scene["lens.thickness.tau"]
    if markers:
        Path(markers, f"{case_id(scene.to_dict())}.{os.getpid()}.{uuid.uuid4().hex}").touch()
    time.sleep(float(os.environ.get("EYELENS_TEST_SLEEP", "0")))
    if E == FAIL_E:
        raise SolverError("no_root: injected failure")
    if E == CRASH_E:
        os._exit(13)
    s = np.linspace(0, 0.7, 8)
    summary = {"converged": E < 5.0, "iterations": int(3 + E), "stop_reason": "tolerance",
               "S_eff_max": 1e-4 * E * tau / 100, "p_min": -4e-5 * E, "p_max": 3e-5 * E,
               "stages_s": {"lens": 0.0, "eye_solve": 0.0}, "wall_s": 0.0,
               "provenance": {"eyelens": "0.1.0", "git_commit": "0123abc", "numpy": "2.4.6", "utc": "2026-12-16"}}
    return Result(scene=scene.to_dict(), summary=summary,
                  lens={"s": s, "R": s * 1.01, "p": 3e-5 * E * np.cos(6 * s)})


def _sweep(n_E=5, taus=(100.0,)):
    return Sweep.build({}, grid={"lens.E": {"linspace": [0.1, 2.0, n_E]}, "lens.thickness.tau": list(taus)})


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


# -- parsing ---------------------------------------------------------------------------------


def slow_solve(scene: Scene, sleep: float = 0.0) -> Result:
    """:func:`eyelens.solve` after a pause (a sweep slow enough to be killed in the middle)."""
    time.sleep(sleep)
    return eyelens.solve(scene)
