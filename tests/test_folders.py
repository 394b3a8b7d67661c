"""Output folders: eyelens never deletes or replaces what it did not write, commits a folder
whole (figures included), and tells a complete folder from a damaged one.

Most cases save a rigid-eye result (milliseconds to solve); the command-line cases run
`eyelens run` in a subprocess, as a user would.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import eyelens
from eyelens import folders
from eyelens.errors import ParameterError
from eyelens.result import KeptConverged, Result

RIGID = {"eye": {"model": "rigid"}}


@pytest.fixture(scope="module")
def rigid():
    return eyelens.solve(RIGID)


@pytest.fixture(scope="module")
def unconverged():
    r = eyelens.solve({"accuracy": "fast", "solver": {"max_iterations": 1}, "output": {"strip": False}})
    assert not r.converged
    return r


def _user_folder(p: Path) -> dict:
    (p / "sub").mkdir(parents=True)
    (p / "thesis.txt").write_text("three years of work")
    (p / "sub" / "data.csv").write_text("1,2,3\n")
    return _snapshot(p)


def _snapshot(p: Path) -> dict:
    return {str(f.relative_to(p)): f.read_bytes() for f in sorted(p.rglob("*")) if f.is_file()}


def _cli(*args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "eyelens.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def _one_line_error(p):
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


# -- refusals -----------------------------------------------------------------------------------
def test_save_refuses_a_users_folder_and_leaves_it_untouched(tmp_path, rigid):
    before = _user_folder(tmp_path / "mydocs")
    with pytest.raises(ParameterError, match="did not write"):
        rigid.save(tmp_path / "mydocs")
    with pytest.raises(ParameterError, match="did not write"):
        rigid.save(tmp_path / "mydocs", overwrite=True)  # overwrite never reaches a user's folder
    assert _snapshot(tmp_path / "mydocs") == before
    assert [p.name for p in tmp_path.iterdir()] == ["mydocs"]  # no staging folder left behind


def test_cli_refuses_a_users_folder_and_the_working_folder(tmp_path):
    before = _user_folder(tmp_path / "mydocs")
    _one_line_error(_cli("run", "--quiet", "--set", 'eye.model="rigid"', "--out", str(tmp_path / "mydocs")))
    for out in (str(tmp_path), ".", "./", "a/b/..", "..", "", "mydocs/sub/.."):
        p = _cli("run", "--quiet", "--set", 'eye.model="rigid"', "--out", out, cwd=tmp_path)
        _one_line_error(p)
    assert _snapshot(tmp_path / "mydocs") == before


def test_regular_file_and_dangling_link_are_refused(tmp_path, rigid):
    f = tmp_path / "notes.txt"
    f.write_text("keep me")
    with pytest.raises(ParameterError, match="is a file"):
        rigid.save(f, overwrite=True)
    assert f.read_text() == "keep me"
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(ParameterError, match="link to nothing"):
        rigid.save(tmp_path / "dangling")
    assert os.path.islink(tmp_path / "dangling") and not (tmp_path / "nowhere").exists()


def test_a_symlink_is_written_through_and_kept(tmp_path, rigid):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    rigid.save(tmp_path / "link")
    rigid.save(tmp_path / "link", overwrite=True)
    assert os.path.islink(tmp_path / "link")
    assert Result.load(tmp_path / "real").summary["p0"] == rigid.summary["p0"]


def test_an_empty_folder_is_used(tmp_path, rigid):
    (tmp_path / "empty").mkdir()
    rigid.save(tmp_path / "empty")
    assert folders.verify(tmp_path / "empty") is None


# -- replacing an earlier result ------------------------------------------------------------
def test_an_earlier_result_is_replaced_only_when_asked(tmp_path, rigid):
    rigid.save(tmp_path / "r")
    with pytest.raises(ParameterError, match="--overwrite"):
        rigid.save(tmp_path / "r")
    rigid.save(tmp_path / "r", overwrite=True)
    assert folders.verify(tmp_path / "r") is None


def test_the_old_result_stays_complete_until_the_new_one_is(tmp_path, rigid, monkeypatch):
    rigid.save(tmp_path / "r")
    seen = []

    def extras(result, stage):  # runs inside the new commit, before it is committed
        seen.append(folders.verify(tmp_path / "r"))
        Result.load(tmp_path / "r")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        rigid.save(tmp_path / "r", overwrite=True, extras=extras)
    assert seen == [None]
    assert folders.verify(tmp_path / "r") is None  # a failed save left the old one as it was
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_exchange_without_renameat2(tmp_path, rigid, monkeypatch):
    monkeypatch.setattr(folders, "_renameat2", None)
    rigid.save(tmp_path / "r")
    rigid.save(tmp_path / "r", overwrite=True)
    assert folders.verify(tmp_path / "r") is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_an_unconverged_result_never_replaces_a_converged_one_unless_asked(tmp_path, rigid, unconverged):
    rigid.save(tmp_path / "r")
    with pytest.raises(KeptConverged):
        unconverged.save(tmp_path / "r", overwrite=True)
    assert Result.load(tmp_path / "r").converged
    unconverged.save(tmp_path / "r", overwrite=True, replace_converged=True)
    assert not Result.load(tmp_path / "r").converged


def test_cli_puts_an_unconverged_result_beside_a_converged_one(tmp_path):
    out = tmp_path / "r"
    assert _cli("run", "--quiet", "--accuracy", "fast", "--set", "output.figures=false", "--out", str(out)).returncode == 0
    p = _cli("run", "--quiet", "--accuracy", "fast", "--set", "output.figures=false", "--set",
             "solver.max_iterations=1", "--overwrite", "--out", str(out))
    assert p.returncode == 3, p.stderr
    assert Result.load(out).converged
    assert not Result.load(tmp_path / "r.not-converged").converged


# -- what a folder holds ------------------------------------------------------------------------
def test_figures_belong_to_the_commit_and_damage_is_detected(tmp_path):
    out = tmp_path / "r"
    p = _cli("run", "--quiet", "--set", 'eye.model="rigid"', "--out", str(out))
    assert p.returncode == 0, p.stderr
    m = folders.read_manifest(out)
    assert m["kind"] == "result" and m["converged"] is True and "standard.png" in m["files"]
    png = out / "standard.png"
    png.write_bytes(png.read_bytes()[:100])  # truncated, as a kill mid-write would
    assert "standard.png" in folders.verify(out)
    with pytest.raises(ParameterError, match="standard.png"):
        Result.load(out)


@pytest.mark.parametrize("damage", ["truncate_npz", "delete_summary", "edit_summary", "delete_manifest",
                                    "garbage_manifest"])
def test_load_refuses_damaged_folders(tmp_path, rigid, damage):
    d = rigid.save(tmp_path / "r")
    if damage == "truncate_npz":
        (d / "result.npz").write_bytes((d / "result.npz").read_bytes()[:500])
    elif damage == "delete_summary":
        (d / "summary.json").unlink()
    elif damage == "edit_summary":
        (d / "summary.json").write_text((d / "summary.json").read_text().replace("true", "false", 1))
    elif damage == "delete_manifest":
        (d / "manifest.json").unlink()
    else:
        (d / "manifest.json").write_text("[1, 2")
    with pytest.raises(ParameterError):
        Result.load(d)


def test_folders_follow_the_umask(tmp_path, rigid):
    old = os.umask(0o027)
    try:
        d = rigid.save(tmp_path / "r")
    finally:
        os.umask(old)
    assert d.stat().st_mode & 0o777 == 0o750
    assert (d / "summary.json").stat().st_mode & 0o777 == 0o640


def test_stale_stages_of_dead_processes_are_removed_live_ones_kept(tmp_path, rigid):
    dead = subprocess.Popen(["true"])
    dead.wait()
    live = subprocess.Popen(["sleep", "30"])
    try:
        for pid, name in ((dead.pid, "gone"), (live.pid, "busy")):
            s = tmp_path / f".r.stage-{pid}-0123abcd"
            s.mkdir()
            (s / ".eyelens-stage").write_text("")
            (s / name).write_text("x")
        user = tmp_path / ".r.stage-1-deadbeef"  # looks like a stage, is not ours: no marker
        user.mkdir()
        rigid.save(tmp_path / "r")
        names = sorted(p.name for p in tmp_path.iterdir())
        assert names == sorted(["r", f".r.stage-{live.pid}-0123abcd", ".r.stage-1-deadbeef"])
    finally:
        live.kill()
        live.wait()


def test_a_stage_of_a_dead_process_not_yet_reaped_is_removed(tmp_path):
    """A sweep worker killed while committing leaves a staging folder and may stay a zombie (dead,
    not yet reaped by its new parent) for a while; a zombie writes nothing, so its stage goes."""
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        deadline = time.time() + 10
        while Path(f"/proc/{zombie.pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
            assert time.time() < deadline
            time.sleep(0.01)
        stage = tmp_path / f".case.stage-{zombie.pid}-deadbeef"
        stage.mkdir()
        (stage / ".eyelens-stage").write_text("")
        (stage / "result.npz").write_bytes(b"half")
        folders.remove_stale_stages(tmp_path)
        assert not stage.exists()
    finally:
        zombie.wait()


def test_provenance_is_recorded_and_loaded(tmp_path, rigid):
    p = Result.load(rigid.save(tmp_path / "r")).provenance
    for k in ("eyelens", "solver_revision", "git_commit", "sundials", "suitesparse", "cholmod", "eigen", "gmsh", "numpy",
              "python", "platform", "utc"):
        assert k in p, k
    assert p["eyelens"] == eyelens.__version__ and p["sundials"].count(".") == 2
    assert p["solver_revision"] == eyelens.SOLVER_REVISION
    assert p["utc"].endswith("+00:00")
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["provenance"] == p


def test_paper_and_geometry_refuse_a_users_folder(tmp_path):
    before = _user_folder(tmp_path / "mydocs")
    _one_line_error(_cli("paper", "--only", "geometry", "--out", str(tmp_path / "mydocs")))
    _one_line_error(_cli("geometry", "--out", str(tmp_path / "mydocs")))
    assert _snapshot(tmp_path / "mydocs") == before


# -- kills ------------------------------------------------------------------------------------
def test_sigkill_during_run_leaves_old_or_new(tmp_path):
    """A few kills at spread moments of `eyelens run --overwrite` (bench/fault_injection.py runs
    many more): the folder is always a complete result, never a mixture."""
    out = tmp_path / "r"
    base = ["run", "--quiet", "--set", 'eye.model="rigid"', "--out", str(out)]
    assert _cli(*base).returncode == 0
    env = {**os.environ, "MPLBACKEND": "Agg"}
    for delay in (0.3, 0.6, 0.9, 1.2, 1.5):
        p = subprocess.Popen([sys.executable, "-m", "eyelens.cli", *base, "--overwrite"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        assert folders.verify(out) is None
    assert _cli(*base, "--overwrite").returncode == 0
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r"]  # the next run cleaned up
