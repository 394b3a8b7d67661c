"""A Dask cluster that loses every worker mid-sweep: the sweep stops with one clear error (its
tasks would otherwise wait forever for a worker) and keeps the cases that finished."""
from __future__ import annotations

import functools
import threading
import time

import pytest

distributed = pytest.importorskip("distributed")

from _sweeps import load_sweep, run_sweep, slow_solve  # noqa: E402
from eyelens import folders  # noqa: E402
from eyelens.sweep import WorkersDying, executor_for, run as sweep_run  # noqa: E402

SWEEP = """\
base = {eye = {model = "rigid"}, output = {figures = false}}
[grid]
"lens.E" = {logspace = [0.1, 2.0, 8]}
"""


def test_a_cluster_without_workers_stops_the_sweep_and_keeps_what_finished(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_run, "NO_WORKERS_GRACE_S", 1.0)  # the default waits 300 s for a new worker
    spec, out = tmp_path / "E.toml", tmp_path / "o"
    spec.write_text(SWEEP)
    lc = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                                  scheduler_port=0)
    outcome = {}

    def sweep():
        try:
            with executor_for(lc.scheduler_address, None) as lanes:
                run_sweep(load_sweep(spec), out, executor=lanes, progress=False,
                          case_fn=functools.partial(slow_solve, sleep=0.5))
        except BaseException as e:  # noqa: BLE001 - handed to the test's thread
            outcome["error"] = e

    t = threading.Thread(target=sweep, daemon=True)  # daemon: a hang fails the test, not the suite
    try:
        t.start()
        deadline = time.monotonic() + 60
        while not (out / "cases").is_dir() or not any(p.name[0] != "." for p in (out / "cases").iterdir()):
            assert time.monotonic() < deadline and t.is_alive(), outcome
            time.sleep(0.05)
        lc.scale(0)  # every worker leaves while cases are queued
        t.join(60)
        assert not t.is_alive(), "the sweep waited for workers that never came"
    finally:
        lc.close()
    assert isinstance(outcome.get("error"), WorkersDying) and "no workers" in str(outcome["error"])
    done = [p for p in (out / "cases").iterdir() if p.name[0] != "."]
    assert 1 <= len(done) < 8 and all(folders.verify(p) is None for p in done)
