"""Bad input on the command line: one line on stderr, exit status 2, no traceback; full and
read-only disks, unwritable folders, and a sweep that finds the disk full."""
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


# -- the command line ---------------------------------------------------------------------------------
def _limit_memory():
    # A reader without bound would otherwise take the machine down before the test fails.
    resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))


@contextmanager
def tmpfs(path: Path, options: str):
    path.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True)
    if p.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {p.stderr.decode().strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", str(path)], check=True)


def run_cli(args, env=None, timeout=60):
    e = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    p = subprocess.Popen([sys.executable, "-m", "eyelens.cli", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=e, preexec_fn=_limit_memory)
    try:
        so, se = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        raise AssertionError(f"{args}: still running after {timeout} s")
    return p.returncode, so, se


def assert_one_line(args, fragment, code, stdout, stderr, status=2):
    lines = stderr.strip().splitlines()
    assert code == status, (args, code, stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith("eyelens: error: "), (args, stderr[-2000:])
    assert fragment in lines[0], (args, fragment, lines[0])
    assert "Traceback" not in stderr, args


def _deep_file(tmp, name, text):
    p = tmp / name
    p.write_text(text + "\n")
    return str(p)


@pytest.fixture(scope="module")
def cli_files(tmp_path_factory):
    t = tmp_path_factory.mktemp("cli_files")
    os.mkfifo(t / "pipe.toml")
    (t / "loop.toml").symlink_to(t / "loop.toml")
    with open(t / "huge.toml", "wb") as f:
        f.truncate(16 * 2**20 + 1)
    (t / "empty.toml").write_bytes(b"")
    (t / "nul.toml").write_bytes(b"[lens]\nE = 0.1\x00\n")
    files_ = {k: str(t / f"{k}.toml") for k in ("pipe", "loop", "huge", "empty", "nul")}
    files_["dir"] = str(t)
    files_["deep_arrays"] = _deep_file(t, "da.toml", "a = " + "[" * DEEP + "]" * DEEP)
    files_["deep_tables"] = _deep_file(t, "dt.toml", "a" + ".a" * DEEP + " = 1")
    files_["twice"] = _deep_file(t, "twice.toml", '"lens.E" = 5.0\n[lens]\nE = 0.3')
    files_["empty_value"] = _deep_file(t, "ev.toml", "lens.E = {}")
    files_["huge_float"] = _deep_file(t, "hf.toml", "[lens]\nE = 1e400")
    files_["date"] = _deep_file(t, "date.toml", "[lens]\nE = 1979-05-27")
    files_["big_int"] = _deep_file(t, "bi.toml", f"[solver]\nmax_iterations = {BIG}")
    files_["out"] = str(t / "out")
    return files_


CLI_CASES = [  # (arguments, fragment of the one line); {name} is a file of cli_files
    (["run", "/dev/zero"], "not a regular file (a character device)"),
    (["run", "{pipe}"], "not a regular file (a named pipe)"),
    (["scene", "--check", "{pipe}"], "not a regular file (a named pipe)"),
    (["sweep", "{pipe}"], "sweep file"),
    (["fit", "--eye", "average", "--lenses", "{pipe}"], "--lenses"),
    (["fit", "--eye", "average", "--lenses", "/dev/zero"], "--lenses"),
    (["fit", "--eye", "{pipe}", "--lenses", str(ROOT / "scenes/catalogues/paper_and_custom.toml")], "scene file"),
    (["scene", "--check", "{dir}"], "a directory"),
    (["scene", "--check", "{loop}"], "symbolic links"),
    (["scene", "--check", "{huge}"], "larger than 16 MiB"),
    (["scene", "--check", "{nul}"], "not valid TOML"),
    (["scene", "--check", "{deep_arrays}"], "nested"),
    (["scene", "--check", "{deep_tables}"], "nested"),
    (["scene", "--check", "{twice}"], "lens.E is given twice"),
    (["scene", "--check", "{empty_value}"], "lens.E = {}"),
    (["scene", "--check", "{huge_float}"], "lens.E = inf"),
    (["scene", "--check", "{date}"], "lens.E"),
    (["scene", "--check", "{big_int}"], "solver.max_iterations"),
    (["run", "--set", f"lens.E={BIG}"], "lens.E = 1111"),
    (["run", "--set", f"solver.max_iterations={BIG}"], "solver.max_iterations = 1111"),
    (["run", "--set", "lens=3", "--set", "lens.E=0.3"], "unknown scene key 'lens'"),
    (["run", "--set", "lens.E=0.3", "--set", "lens.E.x=1"], "unknown scene key 'lens.E.x'"),
    (["run", "--set", "lens.E.x=1", "--set", "lens.E=0.3"], "unknown scene key 'lens.E.x'"),
    (["run", "--set", "lens.E=0.3", "--set", "lens={E = 0.4}"], "lens.E is given twice"),
    (["run", "--set", "lens.E=" + "[" * DEEP + "]" * DEEP], "--set 'lens.E': nested"),
    (["run", "--set", "lens.E=" + "[" * 40 + "]" * 40], "nested"),
    (["run", "--set", "=1"], "unknown scene key ''"),
    (["run", "--set", ".=1"], "unknown scene key '.'"),
    (["run", "--set", "lens.E.=1"], "unknown scene key 'lens.E.'"),
    (["run", "--set", "lëns.E=1"], "unknown scene key 'lëns.E'"),
    (["run", "--set", "lens.E=\"nan\""], "lens.E = 'nan'"),
    (["run", "--set", "lens.E=-inf"], "lens.E = -inf"),
    (["run", "--set", "lens.E=1e400"], "lens.E = inf"),
    (["run", "--set", "lens.E=-0.0"], "lens.E = -0.0"),
    (["run", "--set", "lens.E=[0.1]"], "lens.E = [0.1]"),
    (["run", "--set", "lens.E={v = 1}"], "unknown scene key 'lens.E.v'"),
    (["run", "--set", "lens.E=1979-05-27"], "lens.E"),
    (["run", "--set", "lens.E=0.3\nlens.nu=0.1"], "lens.E = '0.3\\nlens.nu=0.1'"),
    (["run", *sum((["--set", f"{k}={v}"] for k, v in THE_HANG.items()), [])], "1.98e+06 vertices"),
    (["geometry", "--out", "/sys/eyelens-test/geometry"], "cannot write /sys/eyelens-test/geometry"),
    (["run", "--out", "{empty}/run", "--set", "eye.model=\"rigid\""], "cannot write"),
]
CLI_OK = [(["scene", "--check", "{empty}"], "ok")]


@pytest.fixture(scope="module")
def cli_runs(cli_files):
    """All CLI cases, two at a time (each is a fresh interpreter with an 8 GB address space)."""
    env = {**os.environ, "MPLBACKEND": "Agg", "EYELENS_MAX_MEMORY_GB": "16"}
    results, running = [], []
    cases = CLI_CASES + CLI_OK
    for i, (args, frag) in enumerate(cases):
        argv = [a.format(**cli_files) if "{" in a and "=" not in a else a for a in args]
        if argv[0] == "run":
            argv[1:1] = ["--quiet", "--accuracy", "fast", "--out", f"{cli_files['out']}/o{i}"]
        p = subprocess.Popen([sys.executable, "-m", "eyelens.cli", *argv], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_limit_memory)
        running.append((argv, frag, p))
        if len(running) == 2 or i == len(cases) - 1:
            for a, f, q in running:
                try:
                    so, se = q.communicate(timeout=60)
                except subprocess.TimeoutExpired:
                    q.kill()
                    so, se = q.communicate()
                    se = "TIMEOUT\n" + se
                results.append((a, f, q.returncode, so, se))
            running = []
    return results


@pytest.mark.parametrize("i", range(len(CLI_CASES)))
def test_cli_bad_input_is_one_line(cli_runs, i):
    args, fragment, code, stdout, stderr = cli_runs[i]
    assert_one_line(args, fragment, code, stdout, stderr)


def test_cli_scene_check_accepts_an_empty_file(cli_runs):
    args, fragment, code, stdout, stderr = cli_runs[len(CLI_CASES)]
    assert code == 0 and stdout.strip().endswith(": ok"), (code, stdout, stderr)


def test_cli_read_only_output_folder(tmp_path):
    with tmpfs(tmp_path / "ro", "ro,size=64k") as ro:
        out = ro / "geometry"
        assert_one_line("geometry", f"cannot write {out}", *run_cli(["geometry", "--out", str(out)]))


def test_cli_full_disk(tmp_path):
    with tmpfs(tmp_path / "full", "size=12k") as full:
        out = full / "run"
        args = ["run", "--quiet", "--out", str(out), "--set", "eye.model=\"rigid\""]
        code, stdout, stderr = run_cli(args)
        assert_one_line(args, f"cannot write {out}", code, stdout, stderr)
        assert "No space left on device" in stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through a 0o500 folder's permissions")
def test_cli_folder_without_write_permission(tmp_path):
    d = tmp_path / "locked"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert_one_line("geometry", f"cannot write {d / 'g'}", *run_cli(["geometry", "--out", str(d / "g")]))
    finally:
        d.chmod(0o700)


def test_sweep_on_a_full_disk_stops_and_resumes(tmp_path):
    """A case whose commit finds the disk full did not fail: the sweep stops in one line, records
    no failed case (failed cases count as done), and a rerun with room computes every case."""
    sweep = tmp_path / "s.toml"
    sweep.write_text('[base]\naccuracy = "fast"\n[base.output]\nstrip = false\nfields = false\n'
                     '[grid]\n"lens.E" = [0.1, 0.2, 0.3]\n')
    with tmpfs(tmp_path / "full", "size=64k") as full:
        out = full / "sw"
        code, stdout, stderr = run_cli(["sweep", str(sweep), "--workers", "0", "--out", str(out)])
        assert code == 2 and "Traceback" not in stderr
        assert stderr.strip().splitlines()[-1] == f"eyelens: error: cannot write {out}: No space left on device"
        assert not list(out.glob("cases/*/row.json"))  # nothing recorded as failed
        subprocess.run(["mount", "-o", "remount,size=8m", str(full)], check=True)
        code, stdout, stderr = run_cli(["sweep", str(sweep), "--workers", "0", "--out", str(out)])
        assert code == 0, stderr
        assert "3 computed now" in stdout
