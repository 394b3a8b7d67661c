"""Cases returned by their workers (lanes with writes=False, as on a Dask cluster without a
shared file system): the sweep's process verifies each file against the SHA-256 the worker
computed and commits the case; a case damaged on the way is computed again, then failed."""
from __future__ import annotations

import pytest

from _sweeps import FAIL_E, _sweep, fake_case, read_table, run_sweep
from eyelens import folders
from eyelens.sweep import InlineExecutor, Lane, Sweep
from eyelens.sweep import run as sweep_run
from eyelens.sweep.case import compute_case

TIMING = ("time_s",)


def _returning():
    return [Lane(InlineExecutor(), depth=1, writes=False)]


def test_returned_cases_equal_cases_written_by_their_worker(tmp_path):
    sw = Sweep.build({}, grid={"lens.E": [0.1, FAIL_E, 1.0]})
    direct = run_sweep(sw, tmp_path / "a", case_fn=fake_case, workers=0, progress=False)
    back = run_sweep(sw, tmp_path / "b", case_fn=fake_case, executor=_returning(), progress=False)
    assert back.failed == direct.failed == 1
    ta, tb = read_table(tmp_path / "a" / "table.csv"), read_table(tmp_path / "b" / "table.csv")
    assert [{k: v for k, v in r.items() if k not in TIMING} for r in ta] == \
           [{k: v for k, v in r.items() if k not in TIMING} for r in tb]
    for r in direct.rows:
        a, b = tmp_path / "a" / "cases" / r["id"], tmp_path / "b" / "cases" / r["id"]
        assert folders.verify(b) is None
        fa, fb = folders.read_manifest(a)["files"], folders.read_manifest(b)["files"]
        assert fa.keys() == fb.keys()
        # the same bytes but for the row (its time) and the NPZ (zip members carry the time)
        assert {k: v for k, v in fa.items() if k not in ("row.json", "result.npz")} == \
               {k: v for k, v in fb.items() if k not in ("row.json", "result.npz")}
    assert "traceback.txt" in folders.read_manifest(tmp_path / "b" / "cases" / back.rows[1]["id"])["files"]


@pytest.mark.parametrize("damaged_times, status", [(1, "ok"), (2, "failed")])
def test_a_case_damaged_on_the_way_is_computed_again(tmp_path, monkeypatch, damaged_times, status):
    calls = []

    def damaging(case_fn, task):
        payload = compute_case(case_fn, task)
        calls.append(task["id"])
        if len(calls) <= damaged_times:
            name = "summary.json"
            payload["files"][name] = payload["files"][name][:-1] + b"X"  # a flipped byte in transit
        return payload

    monkeypatch.setattr(sweep_run, "compute_case", damaging)
    run = run_sweep(_sweep(1), tmp_path / "o", case_fn=fake_case, executor=_returning(), progress=False)
    assert len(calls) == 2 and run.rows[0]["status"] == status
    if status == "failed":
        assert run.rows[0]["error_type"] == "ReturnedDamaged" and "summary.json arrived" in run.rows[0]["error"]
    assert folders.verify(tmp_path / "o" / "cases" / run.rows[0]["id"]) is None
