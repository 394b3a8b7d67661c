"""What a sweep does per case stays O(1) in the number of cases: no scan of cases/ per commit,
and the table (rewritten whole) rewritten less often as it grows costly."""
from __future__ import annotations

import time

from _sweeps import _sweep, fake_case, run_sweep
from eyelens import folders
from eyelens.sweep import folder as sweep_folder


def test_two_scans_of_the_case_folders_per_run_not_one_per_case(tmp_path, monkeypatch):
    scans = []
    real = folders.remove_stale_stages
    monkeypatch.setattr(folders, "remove_stale_stages", lambda *a, **k: (scans.append(a), real(*a, **k))[1])
    run = run_sweep(_sweep(8), tmp_path / "o", case_fn=fake_case, workers=0, progress=False)
    assert run.computed == 8
    # when the sweep took the folder, and when it let it go (what workers that died meanwhile left)
    assert [a[0] for a in scans] == [tmp_path / "o" / "cases"] * 2


def test_a_costly_table_is_rewritten_less_often(tmp_path, monkeypatch):
    writes = []
    real = sweep_folder.write_table

    def slow_write(*a, **k):
        time.sleep(0.05)  # a large table
        writes.append(time.perf_counter())
        return real(*a, **k)

    monkeypatch.setattr(sweep_folder, "write_table", slow_write)
    monkeypatch.setenv("EYELENS_TEST_SLEEP", "0.01")
    run_sweep(_sweep(40), tmp_path / "o", case_fn=fake_case, workers=0, progress=False, table_every_s=0)
    # Asked for a table after every case (table_every_s=0), but a 50 ms rewrite sets the next
    # one >= 1 s later (run.TABLE_SHARE = 5 %): over the 40 x >= 10 ms of cases a handful of
    # rewrites, plus the final one, instead of 40.
    assert len(writes) <= 6, len(writes)
