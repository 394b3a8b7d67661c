"""Sweeps: sweep-file parsing, resumable parallel execution, failures, Dask, the table.

The execution tests inject ``fake_case``, a cheap stand-in for :func:`eyelens.solve` (smooth
functions of the swept keys, optional sleep and marker files), so they test the execution
layer in seconds; the end-to-end test runs real rigid-eye scenes.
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
def _snapshot(p: Path) -> dict:
    return {str(f.relative_to(p)): f.read_bytes() for f in sorted(p.rglob("*")) if f.is_file()}


def _rewrite_row(case_dir: Path, row):
    """Replace row.json and re-sign the manifest: only the row check can tell it from a good case."""
    (case_dir / "row.json").write_text(json.dumps(row))
    folders.write_manifest(case_dir, "case")


def test_damaged_cases_are_recomputed_and_counted(tmp_path):
    """Issue 12 §3: a truncated result.npz or a deleted summary.json counted as done (and
    Result.load failed later); a row.json that is JSON but not a row crashed the sweep."""
    sw = _sweep(n_E=10)
    out = tmp_path / "o"
    run_sweep(sw, out, case_fn=fake_case, workers=0, progress=False)
    d = [out / "cases" / c.id for c in sw.cases]
    with open(d[0] / "result.npz", "r+b") as f:
        f.truncate(100)
    (d[1] / "summary.json").unlink()
    for i, bad in ((2, []), (3, {}), (4, 1), (5, {"index": 0})):
        _rewrite_row(d[i], bad)
    good = json.loads((d[6] / "row.json").read_text())
    _rewrite_row(d[6], {**good, "status": "done"})  # a status that is not one of STATUSES
    _rewrite_row(d[7], {**good, "id": sw.cases[7].id, "index": 3})  # a row placed elsewhere
    (d[8] / "summary.json").unlink()
    folders.write_manifest(d[8], "case")  # "ok" without a result, signed
    again = run_sweep(sw, out, case_fn=fake_case, workers=0, progress=False)
    assert again.damaged == 9 and again.computed == 9 and again.skipped == 1
    for c in sw.cases:
        assert Result.load(out / "cases" / c.id).summary["S_eff_max"] > 0
    rows = read_table(out / "table.csv")
    assert [(r["index"], r["id"]) for r in rows] == [(c.index, c.id) for c in sw.cases]
    with open(d[0] / "result.npz", "r+b") as f:  # --plot's reader checks the same way
        f.truncate(100)
    meta, loaded = load_output(out)
    assert [r["id"] for r in loaded] == [c.id for c in sw.cases[1:]]
    assert [r["id"] for r in read_table(out / "table.csv")] == [c.id for c in sw.cases[1:]]


def test_another_sweep_definition_is_refused_naming_what_differs(tmp_path):
    out = tmp_path / "o"
    run_sweep(Sweep.build({}, grid={"lens.E": [0.1, 0.2, 0.3]}), out, case_fn=fake_case, workers=0, progress=False)
    before = _snapshot(out)
    for grid, what in (({"lens.E": [0.3, 0.2, 0.1]}, "the same 3 cases in another order (from index 0)"),
                       ({"lens.E": [0.1, 0.2, 0.3], "lens.nu": [0.49]}, "swept keys ['lens.E'] there, ['lens.E', 'lens.nu'] here"),
                       ({"lens.E": [0.1, 0.2, 0.4, 0.5]}, "3 cases there, 4 here, 2 of them the same scene")):
        with pytest.raises(ParameterError) as e:
            run_sweep(Sweep.build({}, grid=grid), out, case_fn=fake_case, workers=0, progress=False)
        assert what in str(e.value) and "--extend" in str(e.value) and "--restart" in str(e.value)
        assert _snapshot(out) == before  # nothing changed


def test_extend_keeps_the_cases_still_in_the_sweep_and_reindexes_them(tmp_path, monkeypatch):
    """Issue 12 §3: reusing a folder after reordering the values and adding a swept key left the
    table in the old order, with the old indices, and reused rows without the new key's column."""
    out, markers = tmp_path / "o", tmp_path / "m"
    markers.mkdir()
    monkeypatch.setenv("EYELENS_TEST_MARKERS", str(markers))
    old = Sweep.build({}, grid={"lens.E": [0.1, 0.2, 0.3]})
    run_sweep(old, out, case_fn=fake_case, workers=0, progress=False)
    # lens.nu = 0.49 is the default: the cases of 0.3 and 0.1 are the same scenes as before.
    new = Sweep.build({}, grid={"lens.E": [0.3, 0.1, 0.5], "lens.nu": [0.49]})
    run = run_sweep(new, out, case_fn=fake_case, workers=0, progress=False, extend=True)
    assert run.computed == 1 and run.skipped == 2
    assert _markers(markers) == {c.id: 1 for c in old.cases} | {new.cases[2].id: 1}  # nothing ran twice
    rows = read_table(out / "table.csv")
    assert [(r["index"], r["id"], r["lens.E"], r["lens.nu"]) for r in rows] == \
        [(c.index, c.id, c.params["lens.E"], 0.49) for c in new.cases]
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["params"] == ["lens.E", "lens.nu"] and [c["id"] for c in meta["cases"]] == [c.id for c in new.cases]
    for c in new.cases:  # each kept row was committed again where the new sweep puts it
        assert folders.verify(out / "cases" / c.id) is None
        row = json.loads((out / "cases" / c.id / "row.json").read_text())
        assert (row["index"], row["params"]) == (c.index, c.params)
    assert (out / "cases" / old.cases[1].id).is_dir()  # not in the new sweep: kept, not in the table
    again = run_sweep(new, out, case_fn=fake_case, workers=0, progress=False)  # now it is this sweep's folder
    assert again.computed == 0 and again.damaged == 0


def test_restart_recomputes_every_case_and_leaves_foreign_files(tmp_path, monkeypatch):
    out, markers = tmp_path / "o", tmp_path / "m"
    markers.mkdir()
    monkeypatch.setenv("EYELENS_TEST_MARKERS", str(markers))
    old = Sweep.build({}, grid={"lens.E": [0.1, 0.2, 0.3]})
    run_sweep(old, out, case_fn=fake_case, workers=0, progress=False)
    (out / "notes.txt").write_text("mine")
    (out / "cases" / "notes.txt").write_text("mine too")
    (out / "cases" / "plots").mkdir()
    (out / "cases" / "plots" / "a.png").write_bytes(b"png")
    new = Sweep.build({}, grid={"lens.E": [0.3, 0.1]})
    run = run_sweep(new, out, case_fn=fake_case, workers=0, progress=False, restart=True)
    assert run.computed == 2 and run.skipped == 0
    assert _markers(markers) == {old.cases[0].id: 2, old.cases[1].id: 1, old.cases[2].id: 2}
    assert sorted(p.name for p in (out / "cases").iterdir()) == sorted([c.id for c in new.cases] + ["notes.txt", "plots"])
    assert (out / "notes.txt").read_text() == "mine" and (out / "cases" / "plots" / "a.png").read_bytes() == b"png"
    assert [r["id"] for r in read_table(out / "table.csv")] == [c.id for c in new.cases]
    with pytest.raises(ParameterError, match="one of them"):
        run_sweep(new, out, case_fn=fake_case, workers=0, progress=False, restart=True, extend=True)


def _user_folder(p: Path) -> dict:
    (p / "sub").mkdir(parents=True)
    (p / "thesis.txt").write_text("three years of work")
    (p / "sub" / "data.csv").write_text("1,2,3\n")
    return _snapshot(p)


def test_an_out_that_is_not_a_sweep_output_is_refused_and_left_untouched(tmp_path):
    user = tmp_path / "mine"
    before = _user_folder(user)
    res = tmp_path / "res"
    fake_case(Scene()).save(res)
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "sweep.json").write_text('{"my": "own sweep.json"}')
    for folder, what in ((user, "not a sweep output"), (res, "not a sweep output"), (garbage, "not a sweep description")):
        snap = _snapshot(folder)
        with pytest.raises(ParameterError, match=what):
            run_sweep(_sweep(), folder, case_fn=fake_case, workers=0, progress=False)
        assert _snapshot(folder) == snap and not (folder / ".lock").exists()
    assert _snapshot(user) == before
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_sweep(_sweep(n_E=2), empty, case_fn=fake_case, workers=0, progress=False).computed == 2
    only_lock = tmp_path / "killed_at_start"  # a sweep killed before it wrote sweep.json
    only_lock.mkdir()
    (only_lock / ".lock").write_text("eyelens sweep lock\n")
    assert run_sweep(_sweep(n_E=2), only_lock, case_fn=fake_case, workers=0, progress=False).computed == 2


def test_an_unusable_lock_file_is_one_line_not_a_traceback(tmp_path):
    out = tmp_path / "o"
    run_sweep(_sweep(n_E=2), out, case_fn=fake_case, workers=0, progress=False)
    (out / ".lock").unlink()
    (out / ".lock").mkdir()
    with pytest.raises(ParameterError, match="cannot create it or its lock file .lock: Is a directory"):
        run_sweep(_sweep(n_E=2), out, case_fn=fake_case, workers=0, progress=False)


def test_cli_sweep_and_fit_refuse_a_users_folder(tmp_path):
    user = tmp_path / "mine"
    before = _user_folder(user)
    env = {**os.environ, "PYTHONPATH": str(Path(eyelens.__file__).resolve().parents[1])}
    for args in (["sweep", str(ROOT / "scenes" / "sweeps" / "rigid_E_lens.toml")],
                 ["fit", "--eye", "average", "--lenses", str(ROOT / "scenes" / "catalogues" / "paper_and_custom.toml")]):
        p = subprocess.run([sys.executable, "-m", "eyelens.cli", *args, "--out", str(user)], capture_output=True,
                           text=True, env=env, timeout=120)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
        assert p.stderr.strip().splitlines() == [f"eyelens: error: --out {str(user)!r} is a folder that is not a sweep "
                                                 "output (no sweep.json) and not empty: refused, nothing in it was "
                                                 "touched; name a new or empty folder"]
    assert _snapshot(user) == before


def test_cases_of_another_version_are_recomputed_unless_reused(tmp_path, monkeypatch, capsys):
    """Issue 12 §3: the id is the scene's hash only, so after a solver fix a resume reused the
    old answers. The version and solver revision that computed a case are in its row."""
    V = eyelens._version  # the owner of the revision, which provenance reads
    out = tmp_path / "o"
    sw = _sweep(n_E=3)
    run_sweep(sw, out, case_fn=fake_case, workers=0, progress=False)
    assert {r["solver_revision"] for r in read_table(out / "table.csv")} == {V.SOLVER_REVISION}
    monkeypatch.setattr(V, "SOLVER_REVISION", V.SOLVER_REVISION + 1)
    capsys.readouterr()
    run = run_sweep(sw, out, case_fn=fake_case, workers=0, progress=True)
    err = capsys.readouterr().err
    assert run.other_versions == 3 and run.computed == 3
    assert (f"cases computed by another eyelens: 3, by eyelens {eyelens.__version__} solver revision "
            f"{V.SOLVER_REVISION - 1}, not by this eyelens {eyelens.__version__} solver revision "
            f"{V.SOLVER_REVISION}: computed again (--reuse-other-versions keeps them)") in err
    assert {r["solver_revision"] for r in read_table(out / "table.csv")} == {V.SOLVER_REVISION}
    assert json.loads((out / "sweep.json").read_text())["version"]["solver_revision"] == V.SOLVER_REVISION
    monkeypatch.setattr(V, "SOLVER_REVISION", V.SOLVER_REVISION + 1)
    run = run_sweep(sw, out, case_fn=fake_case, workers=0, progress=True, reuse_other_versions=True)
    assert run.other_versions == 3 and run.computed == 0 and "kept (--reuse-other-versions)" in capsys.readouterr().err


def test_the_table_keeps_the_git_commit_of_the_provenance_and_the_version_of_every_row(tmp_path):
    sw = Sweep.build({}, grid={"lens.E": [0.1, FAIL_E]})
    run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False)
    head = (tmp_path / "o" / "table.csv").read_text().splitlines()[0].split(",")
    assert [c for c in head if c.startswith("provenance.")] == ["provenance.git_commit"]
    assert head[:9] == ["index", "id", "lens.E", "status", "error_type", "error", "time_s", "eyelens", "solver_revision"]
    for r in read_table(tmp_path / "o" / "table.csv"):  # the failed case too
        assert (r["eyelens"], r["solver_revision"]) == (eyelens.__version__, eyelens.SOLVER_REVISION)


def test_stale_temporary_files_of_the_table_are_removed_at_lock(tmp_path):
    out = tmp_path / "o"
    run_sweep(_sweep(n_E=2), out, case_fn=fake_case, workers=0, progress=False)
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(gone.stdout)  # a process that has ended
    stale = [f".table.csv.{dead}.1.tmp", f".table.parquet.{dead}.1.tmp", f".sweep.json.{dead}.7.tmp"]
    live = f".table.csv.{os.getppid()}.1.tmp"  # a live process's: left alone
    for name in stale + [live, "mine.tmp"]:
        (out / name).write_text("x")
    run_sweep(_sweep(n_E=2), out, case_fn=fake_case, workers=0, progress=False)
    assert not any((out / n).exists() for n in stale)
    assert (out / live).exists() and (out / "mine.tmp").exists()


def test_cli_resume_says_what_it_found(tmp_path):
    from eyelens.cli import main

    def sweep_file(values):
        return _write(tmp_path, f'[base]\neye = {{model = "rigid"}}\n[grid]\n"lens.E" = {values}\n')

    out = tmp_path / "o"
    args = ["--out", str(out), "--workers", "0"]
    assert main(["sweep", str(sweep_file([0.1, 0.2, 0.3])), *args]) == 0
    case = next((out / "cases").iterdir())
    (case / "summary.json").unlink()
    import contextlib
    import io

    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        assert main(["sweep", str(sweep_file([0.1, 0.2, 0.3])), *args]) == 0
    assert "3 cases (1 computed now, 2 earlier, 1 found damaged)" in buf.getvalue()
    assert "damaged case folders, computed again: 1 (the first: " in err.getvalue()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["sweep", str(sweep_file([0.3, 0.2, 0.1])), *args]) == 2
    assert len(err.getvalue().strip().splitlines()) == 1 and "another order" in err.getvalue()
    assert main(["sweep", str(sweep_file([0.3, 0.2, 0.1])), *args, "--extend"]) == 0
    assert [r["lens.E"] for r in read_table(out / "table.csv")] == [0.3, 0.2, 0.1]


KILL_SCRIPT = """
import sys
sys.path[:0] = [{tests!r}]
from test_sweep import fake_case
from eyelens.sweep import Sweep, run_sweep
if __name__ == "__main__":
    sw = Sweep.build({{}}, grid={{"lens.E": {{"linspace": [0.1, 2.0, 25]}}, "lens.thickness.tau": [70, 90, 110, 130]}})
    run_sweep(sw, {out!r}, case_fn=fake_case, workers=2, progress=False)
"""


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _markers(d: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for p in d.iterdir():
        counts[p.name.split(".")[0]] = counts.get(p.name.split(".")[0], 0) + 1
    return counts


def _kill_sweep_at(out: Path, markers: Path, n_cases: int, pause: float):
    """Start the sweep of KILL_SCRIPT, SIGKILL it (the sweep process only) once ``n_cases`` case
    folders exist and ``pause`` more seconds passed, and wait until its workers are gone."""
    here = str(Path(eyelens.__file__).resolve().parents[1])  # the eyelens this test imports
    env = {**os.environ, "EYELENS_TEST_MARKERS": str(markers), "EYELENS_TEST_SLEEP": "0.03",
           "PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}
    script = KILL_SCRIPT.format(tests=str(ROOT / "tests"), out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True)
    try:
        deadline = time.time() + 60
        while len(list(out.glob("cases/[!.]*"))) < n_cases:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            assert time.time() < deadline
            time.sleep(0.005)
        time.sleep(pause)
        os.kill(proc.pid, signal.SIGKILL)  # its workers must notice
        proc.wait()
        worker_pids = {int(p.name.split(".")[1]) for p in markers.iterdir()}
        deadline = time.time() + 10
        while any(_alive(p) for p in worker_pids):
            assert time.time() < deadline, "workers outlived the killed sweep"
            time.sleep(0.05)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _complete(out: Path) -> set[str]:
    return {p.name for p in out.glob("cases/[!.]*") if folders.verify(p) is None}


def test_killed_sweep_resumes_without_recomputing(tmp_path):
    """SIGKILL the sweep at three random moments (seeded: during a case, a commit or a table
    write), damage two complete cases after each kill, resume: a complete case is never computed
    again, every other case (the damaged ones too) once per run until it is complete, and the
    final table is sweep.json's case list with each case's own numbers."""
    rng = random.Random(20261216)
    out, markers = tmp_path / "o", tmp_path / "markers"
    markers.mkdir()
    sw = Sweep.build({}, grid={"lens.E": {"linspace": [0.1, 2.0, 25]}, "lens.thickness.tau": [70, 90, 110, 130]})
    counts: dict[str, int] = {}
    complete: set[str] = set()
    for kill in range(3):
        _kill_sweep_at(out, markers, len(list(out.glob("cases/[!.]*"))) + rng.randint(5, 25), rng.uniform(0, 0.06))
        now, after = _complete(out), _markers(markers)
        for c in sw.cases:
            ran = after.get(c.id, 0) - counts.get(c.id, 0)
            assert ran == (0 if c.id in complete else 1 if c.id in now else ran) and ran in (0, 1), (kill, c.index)
        counts, complete = after, now
        for cid, damage in zip(rng.sample(sorted(complete), 2), ("result.npz", "summary.json")):
            if damage == "result.npz":
                with open(out / "cases" / cid / damage, "r+b") as f:
                    f.truncate(50)
            else:
                (out / "cases" / cid / damage).unlink()
            complete.discard(cid)
    assert 20 <= len(complete) < 95
    damaged = {p.name for p in out.glob("cases/[!.]*")} - complete

    os.environ["EYELENS_TEST_MARKERS"] = str(markers)
    try:
        run = run_sweep(sw, out, case_fn=fake_case, workers=2, progress=False)
    finally:
        del os.environ["EYELENS_TEST_MARKERS"]
    assert run.damaged == len(damaged) >= 2
    assert run.skipped == len(complete) and run.computed == 100 - len(complete)
    after = _markers(markers)
    for c in sw.cases:  # complete cases never ran again; the others exactly once more
        assert after[c.id] == counts.get(c.id, 0) + (c.id not in complete)
    meta = json.loads((out / "sweep.json").read_text())
    rows = read_table(out / "table.csv")
    assert [(r["index"], r["id"]) for r in rows] == [(c["index"], c["id"]) for c in meta["cases"]] \
        == [(c.index, c.id) for c in sw.cases]
    for r in rows:
        assert r["status"] == "ok"
        assert Result.load(out / "cases" / r["id"]).summary["S_eff_max"] == r["S_eff_max"]
    assert not [p for p in (out / "cases").iterdir() if p.name.startswith(".")]  # no staging left
    assert not list(out.glob(".*.tmp"))  # no temporary table left


def test_second_sweep_on_the_same_folder_is_refused(tmp_path):
    import fcntl

    out = tmp_path / "o"
    out.mkdir()
    with open(out / ".lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ParameterError, match="another sweep is running"):
            run_sweep(_sweep(), out, case_fn=fake_case, workers=0, progress=False)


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
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None))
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


def test_cli_reports_a_bad_sweep_file(tmp_path, capsys):
    from eyelens.cli import main

    p = _write(tmp_path, '[grid]\n"lens.EE" = [0.1]\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "grid.lens.EE" in capsys.readouterr().err


def test_shipped_sweep_files_are_valid():
    n = {p.name: len(load_sweep(p).cases) for p in sorted((ROOT / "scenes" / "sweeps").glob("*.toml"))}
    assert n["E_lens.toml"] == 8 and n["shapes.toml"] == 12
    assert n["lens_design.toml"] == 3 * 5 * 4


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
