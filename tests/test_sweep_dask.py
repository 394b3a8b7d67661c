"""Sweeps on a Dask cluster whose workers cannot write the output folder: they return each case
to the client, which verifies and commits it; killed, the sweep resumes; the result equals a
local run bit for bit.

The workers are real ``dask worker`` processes, each in its own mount namespace (``unshare -m``)
in which the folder that holds the sweep's output is bind-mounted read-only: the same folder,
seen but not writable, as on a cluster whose nodes do not share the client's disk (there the
folder would be absent; read-only makes a write fail loudly with EROFS instead of going
somewhere unseen). A mount namespace needs root (CAP_SYS_ADMIN): elsewhere the test is skipped.
"""
from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from _sweeps import ROOT, load_sweep, run_sweep  # noqa: E402
from eyelens import cli  # noqa: E402
from eyelens.sweep import dask_lanes  # noqa: E402

EYELENS_DIR = str(Path(cli.__file__).resolve().parents[1])  # the eyelens under test: checkout or venv

N_CASES = 12
SWEEP = """\
base = {accuracy = "fast", output = {strip = false}}
[grid]
"lens.E" = {logspace = [0.1, 2.0, %d]}
""" % N_CASES
# Columns that differ between two runs of the same cases: when and how fast, not what.
TIMING = ("time_s", "wall_s")
# A multithreaded BLAS (OpenBLAS under CHOLMOD) rounds differently with another number of
# threads; a sweep worker runs one. The workers and the local reference run alike.
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _env() -> dict:
    return {**os.environ, **ONE_THREAD,
            "PYTHONPATH": os.pathsep.join([EYELENS_DIR, str(ROOT / "tests")])}


def _can_mount_read_only(tmp: Path) -> bool:
    d = tmp / "probe"
    d.mkdir()
    cmd = f"mount --bind {d} {d} && mount -o remount,bind,ro {d} && ! touch {d}/x 2>/dev/null"
    ok = shutil.which("unshare") and subprocess.run(["unshare", "-m", "sh", "-c", cmd],
                                                    capture_output=True).returncode == 0
    d.rmdir()
    return bool(ok)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(scheduler address, the folder the workers see read-only); 2 workers of 1 thread."""
    tmp = tmp_path_factory.mktemp("dask")
    if not _can_mount_read_only(tmp):
        pytest.skip("needs root for a mount namespace (unshare -m) with a read-only bind mount")
    shared = tmp / "shared"
    shared.mkdir()
    lc = distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=":0", scheduler_port=0)
    env = _env()
    mount = f"mount --bind {shared} {shared} && mount -o remount,bind,ro {shared}"
    worker = (f"exec {sys.executable} -m distributed.cli.dask_worker {lc.scheduler_address} --nthreads 1 "
              f"--no-nanny --no-dashboard --local-directory {tmp}")
    procs = [subprocess.Popen(["unshare", "-m", "sh", "-c", f"{mount} && {worker}"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
    client = distributed.Client(lc)
    try:
        client.wait_for_workers(2, timeout=60)
        yield lc.scheduler_address, shared, client
    finally:
        client.close()
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(10)
        lc.close()


def _probe_write(folder: str):
    try:
        Path(folder, "probe").write_text("")
    except OSError as e:
        return e.errno
    return 0


def test_the_workers_cannot_write_the_folder(cluster):
    addr, shared, client = cluster
    assert set(client.run(_probe_write, str(shared)).values()) == {errno.EROFS}
    assert _probe_write(str(shared)) == 0  # the client can


def test_killed_and_resumed_it_equals_a_local_run(cluster, tmp_path):
    addr, shared, client = cluster
    spec = tmp_path / "E.toml"
    spec.write_text(SWEEP)
    out = shared / "o"
    # A client in its own process, killed once a few cases are committed.
    script = tmp_path / "client.py"
    script.write_text(textwrap.dedent(f"""
        import functools
        from _sweeps import load_sweep, run_sweep, slow_solve
        from eyelens.sweep import executor_for
        with executor_for({addr!r}, None) as lanes:
            run_sweep(load_sweep({str(spec)!r}), {str(out)!r}, executor=lanes, progress=False,
                      case_fn=functools.partial(slow_solve, sleep=0.3))
    """))
    proc = subprocess.Popen([sys.executable, str(script)], env=_env())
    try:
        t0 = time.monotonic()
        while _committed(out) < 3 and time.monotonic() - t0 < 60 and proc.poll() is None:
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    first = _committed(out)
    assert 3 <= first < N_CASES, f"the kill came too late or too early: {first} cases committed"
    # Resumed from the command line, on the same cluster.
    assert cli.main(["sweep", str(spec), "--out", str(out), "--dask", addr, "--quiet"]) == 0
    assert _committed(out) == N_CASES
    local = tmp_path / "local"  # in a process of its own, as the workers (ONE_THREAD)
    subprocess.run([sys.executable, "-m", "eyelens.cli", "sweep", str(spec), "--out", str(local), "--workers", "0",
                    "--quiet"], env=_env(), check=True, stdout=subprocess.DEVNULL)
    _assert_same(out, local)


def test_shared_fs_makes_the_workers_write(cluster, tmp_path):
    """--dask-shared-fs: the workers commit the cases themselves; here they cannot, and each
    case's row says why (the client records it)."""
    addr, shared, client = cluster
    sw = load_sweep(_write_spec(tmp_path))
    run = run_sweep(sw, shared / "s", executor=dask_lanes(client, shared_fs=True), progress=False)
    assert run.failed == N_CASES
    assert all("read-only" in r["error"] for r in run.rows), run.rows[0]["error"]


def _write_spec(tmp_path) -> Path:
    p = tmp_path / "E.toml"
    p.write_text(SWEEP)
    return p


def _committed(out: Path) -> int:
    d = out / "cases"
    return sum(1 for e in os.scandir(d) if not e.name.startswith(".")) if d.is_dir() else 0


def _assert_same(a: Path, b: Path):
    """Every case: the same arrays bit for bit, the same row but for the timings."""
    from eyelens.result import Result
    from eyelens.sweep import read_table

    ta, tb = read_table(a / "table.csv"), read_table(b / "table.csv")
    assert len(ta) == len(tb) == N_CASES
    for ra, rb in zip(ta, tb):
        keep = [k for k in ra if k not in TIMING and not k.startswith("stages_s.")]
        assert {k: ra[k] for k in keep} == {k: rb[k] for k in keep}
        x, y = Result.load(a / "cases" / ra["id"]), Result.load(b / "cases" / rb["id"])
        for g in ("lens", "surface", "fields", "history"):
            gx, gy = getattr(x, g), getattr(y, g)
            assert gx.keys() == gy.keys()
            for k in gx:
                np.testing.assert_array_equal(gx[k], gy[k], err_msg=f"{ra['id']} {g}/{k}")
