"""Input bounds: work refused before it starts (a mesh that would not fit in memory, input files
that are not regular files or are too large), and odd values that once gave a traceback, a
hang or a silent choice: huge integers, conflicting spellings of one key, nesting thousands of
levels deep, NumPy values, solver.omega > 1 outside Anderson, unwritable output folders.
Each refusal is one line naming the parameter (ParameterError; exit status 2 from the CLI).
"""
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

from _input import BIG, DEEP, ROOT, THE_HANG, bounded_memory, no_hang, refused  # noqa: F401


# -- memory: estimated from the size field and refused before gmsh starts ---------------------------


@pytest.fixture
def no_gmsh(monkeypatch):
    def started(*_):
        raise AssertionError("gmsh started")
    monkeypatch.setattr(meshing, "_run_gmsh", started)


def test_memory_estimate_refuses_before_gmsh(monkeypatch, no_gmsh):
    # 1.98e6 vertices: under the vertex limit, and was still meshing at 3 GB after 400 s.
    monkeypatch.delenv("EYELENS_MAX_MEMORY_GB", raising=False)
    monkeypatch.setattr(meshing.sizes, "available_memory", lambda: 24e9)  # this machine's MemAvailable
    msg = refused(lambda: pipeline.solve(Scene({}, **THE_HANG)), *THE_HANG, "1.98e+06 vertices", "GB",
                  "EYELENS_MAX_MEMORY_GB")
    assert "75 % of the 24 GB available" in msg


@pytest.mark.parametrize("env, fragment", [("0.01", "EYELENS_MAX_MEMORY_GB = 0.01"),
                                           ("abc", "EYELENS_MAX_MEMORY_GB = 'abc'"),
                                           ("-1", "EYELENS_MAX_MEMORY_GB = '-1'"),
                                           ("nan", "EYELENS_MAX_MEMORY_GB = 'nan'"),
                                           ("0", "EYELENS_MAX_MEMORY_GB = '0'")])
def test_memory_limit_from_the_environment(monkeypatch, no_gmsh, env, fragment):
    monkeypatch.setenv("EYELENS_MAX_MEMORY_GB", env)
    refused(lambda: mesh_eye_average(0.0026), fragment)


def mesh_eye_average(size):
    return meshing.mesh_eye(eye("average"), size)


def test_memory_limit_can_be_raised(monkeypatch):
    monkeypatch.setenv("EYELENS_MAX_MEMORY_GB", "1000")
    monkeypatch.setattr(meshing.sizes, "available_memory", lambda: 1e6)  # ignored once the variable is set
    assert mesh_eye_average(0.02).n_vertices > 0


def test_bytes_per_vertex_bounds_a_measured_solve():
    # The constant (bench/memory_per_vertex.py) must stay above what a solve really takes.
    # VmHWM, not ru_maxrss: a child's ru_maxrss starts at its parent's (this pytest's) size.
    code = ("import json, eyelens.pipeline as pl, eyelens.meshing as m\n"
            "from eyelens.scene import Scene\n"
            "m.mesh_eye(Scene().eye_shape(), 0.05)\n"
            "kb = lambda: int(next(l for l in open('/proc/self/status') if l.startswith('VmHWM:')).split()[1])\n"
            "base = kb(); n = pl.solve(Scene()).summary['n_vertices']\n"
            "print(json.dumps([n, (kb() - base) * 1024]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    n, peak = json.loads(out.splitlines()[-1])
    assert peak < meshing.BYTES_PER_VERTEX * n, (peak / n, meshing.BYTES_PER_VERTEX)
    assert peak > 0.5 * meshing.BYTES_PER_VERTEX * n, "the constant is far too pessimistic"


# -- input files: regular files only, at most files.MAX_TOML_BYTES --------------------------------
@pytest.fixture
def odd_files(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    loop = tmp_path / "loop.toml"
    loop.symlink_to(loop)
    huge = tmp_path / "huge.toml"
    with open(huge, "wb") as f:  # sparse: takes no disk space
        f.truncate(files.MAX_TOML_BYTES + 1)
    nul = tmp_path / "nul.toml"
    nul.write_bytes(b"[lens]\nE = 0.1\x00\n")
    return {"fifo": fifo, "zero": Path("/dev/zero"), "dir": tmp_path, "loop": loop, "huge": huge, "nul": nul}


FILE_CASES = [("fifo", "not a regular file (a named pipe)"), ("zero", "not a regular file (a character device)"),
              ("dir", "not a regular file (a directory)"), ("loop", "symbolic links"),
              ("huge", "larger than 16 MiB"), ("nul", "not valid TOML")]
READERS = {"scene file": lambda p: Scene.from_toml(p), "sweep file": lambda p: sweep.load_sweep(p),
           "--lenses": lambda p: fit.load_catalogue(p)}


@pytest.mark.parametrize("what", sorted(READERS))
@pytest.mark.parametrize("kind, fragment", FILE_CASES)
def test_every_toml_reader_refuses_odd_files(odd_files, what, kind, fragment):
    p = odd_files[kind]
    with bounded_memory():
        refused(lambda: READERS[what](p), f"{what} {str(p)!r}", fragment)


def test_size_cap_holds_when_stat_reports_no_size(monkeypatch):
    # /proc files are regular but report size 0: the read itself is bounded.
    monkeypatch.setattr(files, "MAX_TOML_BYTES", 8)
    refused(lambda: files.read_toml("/proc/self/environ", "scene file"), "larger than 8 bytes")


def test_empty_scene_file_is_the_baseline(tmp_path):
    p = tmp_path / "empty.toml"
    p.write_bytes(b"")
    assert Scene.from_toml(p) == Scene() and not Scene.from_toml(p).to_dict(resolved=False)


@pytest.mark.parametrize("path, fragment", [("a\0b.toml", "NUL"), (3, "expected a file path")])
def test_odd_paths(path, fragment):
    refused(lambda: Scene.from_toml(path), fragment)


# -- one key, one spelling ----------------------------------------------------------------------------
@pytest.mark.parametrize("data", [
    {"lens": {"E": 0.3}, "lens.E": 7.0},
    {"lens.E": 7.0, "lens": {"E": 0.3}},
    {"lens": {"thickness.tau": 50.0, "thickness": {"tau": 60.0}}},
])
def test_two_spellings_of_one_key_are_refused(data):
    msg = refused(lambda: Scene(data), "given twice")
    assert '"lens.E"' in msg or '"thickness.tau"' in msg, msg


def test_two_spellings_in_a_toml_file(tmp_path):
    p = tmp_path / "twice.toml"
    p.write_text('"lens.E" = 5.0\n[lens]\nE = 0.3\n')
    refused(lambda: Scene.from_toml(p), "lens.E is given twice", '"lens.E"', "lens.E")


def test_two_spellings_in_a_catalogue():
    data = {"lenses": {"a": {"thickness.tau": 50.0, "thickness": {"tau": 60.0}}}}
    refused(lambda: fit.catalogue_from_dict(data), "thickness.tau is given twice")


def test_keyword_keys_override_the_data():
    # Scene(data, **flat): two arguments, the second wins (as --set on a scene file).
    assert Scene({"lens": {"E": 0.3}}, **{"lens.E": 0.4})["lens.E"] == 0.4


@pytest.mark.parametrize("flat, fragment", [
    ({"lens": 3, "lens.E": 0.3}, "unknown scene key 'lens'"),
    ({"lens.E": 0.3, "lens.E.x": 1}, "unknown scene key 'lens.E.x'"),
    ({"lens.E.x": 1, "lens.E": 0.3}, "unknown scene key 'lens.E.x'"),
])
def test_replace_refuses_keys_inside_values(flat, fragment):
    refused(lambda: Scene().replace(**flat), fragment)


@pytest.mark.parametrize("data, fragment", [
    ({"lens": {"E": {}}}, "lens.E = {}"),       # an empty table is not a number
    ({"colour": {}}, "unknown scene key 'colour'"),
])
def test_empty_tables_are_not_ignored(data, fragment):
    refused(lambda: Scene(data), fragment)


def test_empty_section_tables_are_fine():
    assert Scene({"lens": {"thickness": {}}, "mesh": {}}) == Scene()


# -- nesting -----------------------------------------------------------------------------------------
def nested(n):
    d = 1.0
    for _ in range(n):
        d = {"a": d}
    return d


def test_deep_python_dict():
    refused(lambda: Scene(nested(DEEP)), "nested", "a.a.a")


@pytest.mark.parametrize("text", ["a = " + "[" * DEEP + "]" * DEEP, "a" + ".a" * DEEP + " = 1",
                                  "a = " + "{b = " * DEEP + "1" + "}" * DEEP, "a = " + "[" * 40 + "]" * 40])
def test_deep_toml(tmp_path, text):
    p = tmp_path / "deep.toml"
    p.write_text(text + "\n")
    refused(lambda: Scene.from_toml(p), f"scene file {str(p)!r}", "nested")


# -- numbers: huge integers, NumPy values -------------------------------------------------------------
@pytest.mark.parametrize("key", ["lens.E", "solver.max_iterations", "mesh.size", "eye.K_c"])
@pytest.mark.parametrize("value", [10**400, -10**400], ids=["1e400", "-1e400"])
def test_huge_integers(key, value):
    msg = refused(lambda: Scene({}, **{key: value}), key)
    assert len(msg) < 300, "the value is shortened in the message"


@pytest.mark.parametrize("key, value, expected", [
    ("lens.E", np.float64(0.3), 0.3), ("lens.E", np.float32(0.25), 0.25), ("lens.E", np.int64(1), 1.0),
    ("lens.E", np.array(0.3), 0.3), ("eye.E", np.float32(0.5), 0.5), ("mesh.size", np.float64(0.003), 0.003),
    ("solver.max_iterations", np.int64(50), 50), ("solver.max_iterations", np.array(7), 7),
    ("mesh.quadrature_degree", np.int32(8), 8), ("output.vtu", np.bool_(False), False),
    ("mesh.curved", np.array(True), True), ("eye.shape", np.str_("steep_cornea"), "steep_cornea"),
    ("eye.e2", -0.0, 0.0),
])
def test_numpy_values_are_accepted_as_python_values(key, value, expected):
    s = Scene({}, **{key: value})
    assert s[key] == expected and type(s[key]) is type(expected)
    json.dumps(s.to_dict())
    if key == "eye.e2":
        assert math.copysign(1, s[key]) == 1  # -0.0 stored as 0.0 (one JSON spelling per scene)


@pytest.mark.parametrize("make", [np.array, tuple, list])
def test_tabulated_profiles_from_arrays(make):
    s = Scene({}, **{"lens.thickness.profile": "tabulated", "lens.thickness.r": make(np.array([0, 0.3, 0.6, 0.8])),
                     "lens.thickness.tau_um": make(np.array([80.0, 100, 150, 60], dtype=np.float32))})
    assert s["lens.thickness.r"] == [0, 0.3, 0.6, 0.8] and all(type(x) is float for x in s["lens.thickness.tau_um"])
    json.dumps(s.to_dict())


@pytest.mark.parametrize("key, value, fragment", [
    ("eye.shape", np.array(["average", "steep_cornea"]), "allowed values are"),
    ("eye.shape", np.array([1.0, 2.0]), "allowed values are"),
    ("eye.shape", ["average"], "allowed values are"),
    ("accuracy", ("fast",), "allowed values are"),
    ("solver.max_iterations", np.float64(1.0), "expected an integer"),
    ("solver.max_iterations", np.float32(10), "expected an integer"),
    ("lens.E", np.float64("nan"), "must be a finite number"),
    ("lens.E", np.array([0.3, 0.4]), "expected a number"),
    ("lens.E", np.datetime64("2024-01-01"), "expected a number"),
    ("lens.E", datetime.date(2024, 1, 1), "expected a number"),
    ("output.vtu", np.int64(1), "expected true or false"),
    ("lens.thickness.r", np.zeros((2, 3)), "lens.thickness.r[0]"),
])
def test_numpy_values_are_refused_in_one_line(key, value, fragment):
    refused(lambda: Scene({}, **{key: value}), key, fragment)


# -- solver.omega: (0.001, 2] for every relaxation ---------------------------------------------------
@pytest.mark.parametrize("relaxation", ["none", "fixed", "aitken", "anderson"])
def test_omega_above_one_for_every_relaxation(relaxation):
    s = Scene({}, **{"accuracy": "fast", "solver.relaxation": relaxation, "solver.omega": 1.5,
                     "output.stresses": False})
    r = pipeline.solve(s)
    assert r.converged and math.isfinite(r.summary["un_max_inward_center"]), r.summary["stop_reason"]


# -- unwritable outputs: one line naming the path ---------------------------------------------------
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES])
def test_cli_reports_write_errors_in_one_line(monkeypatch, capsys, tmp_path, code):
    def full(self, folder, **_):
        raise OSError(code, os.strerror(code))  # as a write() on a full disk: no file name
    monkeypatch.setattr(Result, "save", full)
    out = tmp_path / "run"
    rc = cli.main(["run", "--quiet", "--out", str(out), "--set", "eye.model=\"rigid\""])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == [f"eyelens: error: cannot write {out}: {os.strerror(code)}"], err
