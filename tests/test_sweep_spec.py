"""Sweep files: grids, zips, ranges, base scenes, case ids, the case limit, planning, the
shipped sweep files and a bad one on the command line."""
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

from _sweeps import CRASH_E, FAIL_E, ROOT, _sweep, _write, fake_case  # noqa: F401


def test_grid_is_the_cartesian_product_in_order(tmp_path):
    sw = load_sweep(_write(tmp_path, """
        [grid]
        "lens.E" = [0.1, 0.2, 0.4]
        "eye.shape" = ["average", "flat_cornea"]
    """))
    assert sw.params == ["lens.E", "eye.shape"]
    assert [c.params for c in sw.cases] == [{"lens.E": e, "eye.shape": s} for e in (0.1, 0.2, 0.4)
                                            for s in ("average", "flat_cornea")]
    assert [c.index for c in sw.cases] == list(range(6))
    for c in sw.cases:  # the case runs what its params say
        assert Scene(c.scene)["lens.E"] == c.params["lens.E"]
        assert Scene(c.scene)["eye.shape"] == c.params["eye.shape"]


def test_zip_groups_vary_together_and_cross_the_grid(tmp_path):
    sw = load_sweep(_write(tmp_path, """
        [[zip]]
        "lens.K" = [0.84, 0.90]
        "lens.z_lens" = [-0.3857, -0.3405]
        [[zip]]
        "lens.E" = [0.1, 0.2]
        "lens.nu" = [0.4, 0.49]
        [grid.lens.thickness]
        tau = [80, 100, 120]
    """))
    assert len(sw.cases) == 2 * 2 * 3
    pairs = {(c.params["lens.K"], c.params["lens.z_lens"]) for c in sw.cases}
    assert pairs == {(0.84, -0.3857), (0.90, -0.3405)}
    assert {(c.params["lens.E"], c.params["lens.nu"]) for c in sw.cases} == {(0.1, 0.4), (0.2, 0.49)}
    assert {c.params["lens.thickness.tau"] for c in sw.cases} == {80, 100, 120}


def test_ranges():
    sw = Sweep.build({}, grid={"lens.E": {"logspace": [0.1, 10, 5]}, "lens.thickness.tau": {"linspace": [70, 150, 3]}})
    E = sorted({c.params["lens.E"] for c in sw.cases})
    tau = sorted({c.params["lens.thickness.tau"] for c in sw.cases})
    # Values are rounded to 12 significant digits so ids are short and reproducible.
    np.testing.assert_allclose(E, [0.1, 10 ** -0.5, 1.0, 10 ** 0.5, 10.0], rtol=1e-11)
    assert tau == [70.0, 110.0, 150.0]
    one = Sweep.build({}, grid={"lens.E": {"linspace": [0.3, 9.0, 1]}})
    assert [c.params["lens.E"] for c in one.cases] == [0.3]


def test_base_file_relative_to_the_sweep_file_and_overrides(tmp_path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "b.toml").write_text("[eye]\nE = 0.5\n")
    sub = tmp_path / "sweeps"
    sub.mkdir()
    sw = load_sweep(_write(sub, 'base = "../scenes/b.toml"\n[grid]\n"lens.E" = [0.1, 0.2]\n'),
                    overrides={"accuracy": "fast"})
    assert all(Scene(c.scene)["eye.E"] == 0.5 and c.scene["accuracy"] == "fast" for c in sw.cases)
    inline = sweep_from_dict({"base": {"eye": {"E": 0.5}}, "grid": {"lens.E": [0.1]}})
    assert Scene(inline.cases[0].scene)["eye.E"] == 0.5


def test_case_ids_are_stable_and_distinct():
    a, b = _sweep(), _sweep()
    assert [c.id for c in a.cases] == [c.id for c in b.cases]
    assert len({c.id for c in a.cases}) == len(a.cases)
    # The id is the resolved scene's: an explicit default is the same case.
    assert case_id(Scene({"lens": {"E": 0.1}}).to_dict()) == case_id(Scene().to_dict())


@pytest.mark.parametrize("text, names", [
    ('[grid]\n"lens.EE" = [0.1]\n', ["grid.lens.EE", "unknown scene key"]),
    ('[zip]\n"lens.K" = [0.84, 0.9]\n"lens.z_lens" = [-0.3857]\n', ["lens.K has 2", "lens.z_lens has 1"]),
    ('[grid]\n"lens.E" = []\n', ["grid.lens.E", "empty"]),
    ('[grid]\n"lens.E" = {linspace = [0.1, 1, 0]}\n', ["grid.lens.E.linspace", "n = 0"]),
    ('[grid]\n"lens.E" = {linspace = [0.1, 1, 2.5]}\n', ["grid.lens.E.linspace", "n = 2.5"]),
    ('[grid]\n"lens.E" = {linspace = [0.1, 1]}\n', ["grid.lens.E.linspace", "[a, b, n]"]),
    ('[grid]\n"lens.E" = {logspace = [0, 1, 3]}\n', ["grid.lens.E.logspace", "> 0"]),
    ('[grid]\n"lens.E" = {geomspace = [0.1, 1, 3]}\n', ["grid.lens.E", "expected a list"]),
    ('[grid]\n"lens.E" = 0.1\n', ["grid.lens.E", "expected a list"]),
    ('[grid]\n"lens.E" = [0.1, -1.0]\n', ["lens.E = -1.0", "allowed range"]),
    ('[grid]\n"lens.E" = [0.1]\n[zip]\n"lens.E" = [0.2]\n', ["'lens.E' is swept twice"]),
    ('[grid]\n"lens.E" = [0.1, 0.2, 0.1]\n', ["{'lens.E': 0.1}", "same scene"]),
    ('[grids]\n"lens.E" = [0.1]\n', ["unknown entry 'grids'"]),
    ('description = "nothing"\n', ["nothing to vary"]),
    ('base = "missing.toml"\n[grid]\n"lens.E" = [0.1]\n', ["missing.toml", "does not exist"]),
    ('[grid]\n"lens.E" = [0.1\n', ["not valid TOML"]),
])
def test_bad_sweep_files_name_the_problem(tmp_path, text, names):
    with pytest.raises(ParameterError) as e:
        load_sweep(_write(tmp_path, text))
    for n in names:
        assert n in str(e.value)


@pytest.mark.parametrize("text, count", [
    ('[grid]\n"lens.E" = {linspace = [0.1, 1, 1000000000]}\n', "1,000,000,000 cases"),
    ('[grid]\n"lens.E" = {logspace = [0.1, 1, 400]}\n"lens.nu" = {linspace = [0.1, 0.4, 400]}\n'
     '[zip]\n"lens.K" = [0.84, 0.9]\n"lens.z_lens" = [-0.3857, -0.3405]\n', "320,000 cases"),
], ids=["linspace-1e9", "grid-x-zip"])
def test_too_many_cases_are_refused_before_anything_is_built(tmp_path, text, count):
    """Issue 12 §4: 1e6 cases ran 200 s into a MemoryError. The count comes from the axis
    lengths alone: refused at once, with next to no memory."""
    import tracemalloc

    path = _write(tmp_path, text)
    tracemalloc.start()
    with pytest.raises(ParameterError) as e:
        load_sweep(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert count in str(e.value) and "limit of 100,000" in str(e.value) and "EYELENS_MAX_CASES" in str(e.value)
    assert peak < 10e6  # not one case built: 1e5 cases would take ~500 MB (each is ~5 kB)


def test_the_case_limit_from_the_file_the_environment_and_the_flag(tmp_path, monkeypatch):
    six = '[grid]\n"lens.E" = [0.1, 0.2, 0.3]\n"lens.thickness.tau" = [80, 100]\n'
    monkeypatch.setenv("EYELENS_MAX_CASES", "6")
    assert len(load_sweep(_write(tmp_path, six)).cases) == 6  # at the limit: allowed
    monkeypatch.setenv("EYELENS_MAX_CASES", "5")
    with pytest.raises(ParameterError, match=r"6 cases \(lens.E: 3 x lens.thickness.tau: 2\) exceed the limit of 5 \(EYELENS_MAX_CASES\)"):
        load_sweep(_write(tmp_path, six))
    assert len(load_sweep(_write(tmp_path, "max_cases = 6\n" + six)).cases) == 6  # the file's own limit wins
    with pytest.raises(ParameterError, match=r"limit of 4 \(--max-cases\)"):  # and the flag wins over both
        load_sweep(_write(tmp_path, "max_cases = 6\n" + six), max_cases=4)
    for bad in ("0", "many", "2.5"):
        monkeypatch.setenv("EYELENS_MAX_CASES", bad)
        with pytest.raises(ParameterError, match=f"EYELENS_MAX_CASES = '{bad}': expected a whole number >= 1"):
            load_sweep(_write(tmp_path, six))
    with pytest.raises(ParameterError, match="sweep max_cases = 'x': expected a whole number >= 1"):
        load_sweep(_write(tmp_path, 'max_cases = "x"\n' + six))


def test_plan_keeps_cache_groups_together():
    sw = Sweep.build({}, grid={"eye.shape": ["average", "flat_cornea", "steep_cornea"], "lens.E": [0.1, 0.2, 0.4, 0.8]})
    # A homogeneous eye's modulus and the lens do not change the factorization.
    assert cache_key(sw.cases[0].scene) == cache_key(sw.cases[3].scene)
    assert cache_key(sw.cases[0].scene) != cache_key(sw.cases[4].scene)
    lanes = plan(sw.cases, 3)
    assert sum(map(len, lanes)) == 12 and {len(q) for q in lanes} == {4}
    for q in lanes:  # 12 cases, 3 eyes, 3 lanes: one eye per lane
        assert len({cache_key(c.scene) for c in q}) == 1
    assert cache_key(Scene({"eye": {"model": "rigid", "shape": "flat_cornea"}}).to_dict()) == "rigid"


# -- execution -------------------------------------------------------------------------------

def test_cli_reports_a_bad_sweep_file(tmp_path, capsys):
    from eyelens.cli import main

    p = _write(tmp_path, '[grid]\n"lens.EE" = [0.1]\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "grid.lens.EE" in capsys.readouterr().err


def test_shipped_sweep_files_are_valid():
    n = {p.name: len(load_sweep(p).cases) for p in sorted((ROOT / "scenes" / "sweeps").glob("*.toml"))}
    assert n["E_lens.toml"] == 8 and n["shapes.toml"] == 12
    assert n["lens_design.toml"] == 3 * 5 * 4
