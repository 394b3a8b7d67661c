"""Running sweeps: cases and the table, failures and dying workers, Dask and other executors,
plots, and end-to-end runs with the real solver.

The execution tests inject ``fake_case`` (tests/_sweeps.py), so they test the execution layer in
seconds; the end-to-end tests run real rigid-eye and elastic scenes.
"""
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


def _table_without_times(path):
    rows = read_table(path)
    return [{k: v for k, v in r.items() if k != "time_s"} for r in rows]


def test_run_writes_cases_and_a_consistent_table(tmp_path):
    sw = _sweep(n_E=4, taus=(80.0, 120.0))
    run = run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False)
    assert run.computed == 8 and run.skipped == 0
    rows = read_table(tmp_path / "o" / "table.csv")
    assert [r["index"] for r in rows] == list(range(8))
    for r, c in zip(rows, sw.cases):
        assert r["id"] == c.id and r["lens.E"] == c.params["lens.E"]
        assert r["S_eff_max"] == pytest.approx(1e-4 * r["lens.E"] * r["lens.thickness.tau"] / 100, rel=1e-15)
        assert r["status"] == "ok" and r["stages_s.lens"] == 0.0  # flattened stages_s
        saved = Result.load(tmp_path / "o" / "cases" / c.id)
        assert saved.summary["S_eff_max"] == r["S_eff_max"]
    again = run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False)
    assert again.computed == 0 and again.skipped == 8


def test_failing_case_is_recorded_and_the_others_finish(tmp_path):
    sw = Sweep.build({}, grid={"lens.E": [0.1, FAIL_E, 0.2, 6.0]})
    run = run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=2, progress=False)
    rows = {r["lens.E"]: r for r in read_table(tmp_path / "o" / "table.csv")}
    assert rows[FAIL_E]["status"] == "failed"
    assert rows[FAIL_E]["error_type"] == "SolverError" and "injected failure" in rows[FAIL_E]["error"]
    assert (tmp_path / "o" / "cases" / sw.cases[1].id / "traceback.txt").exists()
    assert rows[6.0]["status"] == "not_converged"
    assert rows[0.1]["status"] == rows[0.2]["status"] == "ok"
    assert run.failed == 1 and run.not_converged == 1
    # Failed cases count as done unless asked to retry.
    assert run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False).computed == 0
    assert run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False, retry_failed=True).computed == 1


def test_a_worker_that_dies_fails_its_case_only(tmp_path):
    sw = Sweep.build({}, grid={"lens.E": [0.1, 0.2, CRASH_E, 0.3, 0.4, 0.5]})
    run = run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=2, progress=False)
    by_E = {r["lens.E"]: r for r in run.rows}
    assert by_E[CRASH_E]["status"] == "failed" and by_E[CRASH_E]["error_type"] == "WorkerDied"
    assert all(by_E[e]["status"] == "ok" for e in (0.1, 0.2, 0.3, 0.4, 0.5))


# -- what is on disk is checked, not trusted ----------------------------------------------------

@pytest.mark.parametrize("how", ["local", "local-threads", "address"])
def test_dask_gives_the_same_table_as_local_processes(tmp_path, how):
    distributed = pytest.importorskip("distributed")
    from contextlib import ExitStack

    from eyelens.sweep import executor_for

    sw = _sweep(n_E=6, taus=(80.0, 120.0))
    run_sweep(sw, tmp_path / "local", case_fn=fake_case, workers=2, progress=False)
    with ExitStack() as stack:
        # `--dask local` / `local-threads` start LocalCluster(n_workers=2, processes=True/False);
        # `--dask ADDRESS` connects to a running scheduler.
        if how == "address":
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"))
            how = cluster.scheduler_address
        lanes = stack.enter_context(executor_for(how, 2))
        assert len(lanes) == 2
        run_sweep(sw, tmp_path / "dask", case_fn=fake_case, executor=lanes, progress=False)
    assert _table_without_times(tmp_path / "dask" / "table.csv") == _table_without_times(tmp_path / "local" / "table.csv")


def test_any_executor_plugs_in(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    sw = _sweep(n_E=4)
    run_sweep(sw, tmp_path / "a", case_fn=fake_case, workers=0, progress=False)
    with ThreadPoolExecutor(2) as ex:
        run_sweep(sw, tmp_path / "b", case_fn=fake_case, executor=ex, progress=False)
    assert _table_without_times(tmp_path / "a" / "table.csv") == _table_without_times(tmp_path / "b" / "table.csv")


def test_plot_and_cli_on_an_existing_output(tmp_path, capsys):
    from eyelens.cli import main

    sw = Sweep.build({}, grid={"lens.E": {"logspace": [0.1, 10, 5]}, "eye.shape": ["average", "flat_cornea"]})
    run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False)
    (tmp_path / "o" / "table.csv").unlink()  # load_output rebuilds it from the case folders
    meta, rows = load_output(tmp_path / "o")
    assert len(rows) == 10 and (tmp_path / "o" / "table.csv").exists()
    assert main(["sweep", str(tmp_path / "o"), "--plot"]) == 0
    for p in ("lens.E", "eye.shape"):
        png = tmp_path / "o" / f"sweep_{p}.png"
        assert png.stat().st_size > 10_000  # a drawn figure, not an empty canvas
    assert main(["sweep", str(tmp_path / "o")]) == 2  # a folder without --plot is bad input



# -- end to end, with the real solver ------------------------------------------------------------
def test_cli_rigid_sweep_end_to_end(tmp_path):
    """On the rigid eye E_lens is a pure factor of the suction pressure (the lens equations are
    linear in it once the geometry is fixed): p0 / E_lens and Sigma are the same for every E."""
    from eyelens.cli import main

    out = tmp_path / "o"
    assert main(["sweep", str(ROOT / "scenes" / "sweeps" / "rigid_E_lens.toml"), "--out", str(out),
                 "--workers", "2", "--plot"]) == 0
    rows = read_table(out / "table.csv")
    assert len(rows) == 36 and all(r["status"] == "ok" for r in rows)
    for shape in ("flat", "average", "steep"):
        rs = [r for r in rows if r["lens.shape"] == shape]
        k = [r["p0"] / r["lens.E"] for r in rs]
        assert max(k) - min(k) <= 1e-12 * abs(k[0])  # rounding of a product
        assert len({r["Sigma"] for r in rs}) == 1
    assert (out / "sweep_lens.E.png").exists() and (out / "sweep_lens.shape.png").exists()


def test_cli_elastic_E_sweep_reproduces_the_papers_doubling_factor(tmp_path):
    """Paper, "Influence of material parameters": doubling E raises the maximum ocular normal
    displacement by a factor from 1.78 (E 25 -> 50) to 1.98 (smaller E); docs/derivations.md D16.3 lists
    1.994 ... 1.952 for E = 1/2 ... 8. Linear response would give 2; the lens stiffening lowers it."""
    from eyelens.cli import main

    out = tmp_path / "o"
    assert main(["sweep", str(ROOT / "scenes" / "sweeps" / "E_lens.toml"), "--out", str(out), "--workers", "2",
                 "--set", "output.strip=false", "--set", "output.vtu=false"]) == 0
    rows = {r["lens.E"]: r for r in read_table(out / "table.csv")}
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows.values())
    for E in (0.1, 0.2, 0.4, 0.8):
        assert 1.9 < rows[2 * E]["un_abs_max"] / rows[E]["un_abs_max"] < 2.0
    assert 1.6 < rows[10.0]["un_abs_max"] / rows[5.0]["un_abs_max"] < 2.0
    assert [r["stages_s.factorization"] > 0 for r in rows.values()].count(True) <= 2  # once per worker


def test_a_worker_death_does_not_kill_a_sweep_process_that_has_meshed(tmp_path):
    """gmsh.initialize resets SIGPIPE to its default (terminate); the sweep must not die when it
    writes to the pipe of a worker that died."""
    import signal

    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # what meshing in this process does
    try:
        sw = Sweep.build({}, grid={"lens.E": [0.1, CRASH_E, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]})
        run = run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=2, progress=False)
        assert run.failed == 1 and len(run.rows) == 8
        assert signal.getsignal(signal.SIGPIPE) == signal.SIG_IGN  # the write raises, not kills
    finally:
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)
