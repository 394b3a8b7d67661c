"""Resuming a sweep: what is on disk is checked (damaged cases, another definition, another
version, stale files, foreign folders), and a killed sweep resumes without recomputing."""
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
    assert head[:9] == ["index", "id", "lens.E_MPa", "status", "error_type", "error", "time_s", "eyelens", "solver_revision"]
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
from _sweeps import fake_case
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
