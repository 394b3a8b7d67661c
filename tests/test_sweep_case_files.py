"""case_files = "summary": a case folder keeps only its summary (and row), the table the same
numbers as with the whole result folder; a resumed sweep takes such cases as done."""
from __future__ import annotations

import pytest

from _sweeps import _write, load_sweep, read_table, run_sweep
from eyelens import folders
from eyelens.errors import ParameterError
from eyelens.result import Result
from eyelens.sweep import Sweep

SWEEP = """\
base = {{eye = {{model = "rigid"}}}}
{files}
[grid]
"lens.E" = [0.2, 0.5, 1.0]
"""
TIMING = ("time_s", "wall_s")


def test_summary_cases_hold_the_summary_and_the_same_numbers(tmp_path):
    full = run_sweep(load_sweep(_write(tmp_path, SWEEP.format(files=""), "a.toml")), tmp_path / "a",
                     workers=0, progress=False)
    lean = run_sweep(load_sweep(_write(tmp_path, SWEEP.format(files='case_files = "summary"'), "b.toml")),
                     tmp_path / "b", workers=0, progress=False)
    for ra, rb in zip(read_table(tmp_path / "a" / "table.csv"), read_table(tmp_path / "b" / "table.csv")):
        keep = [k for k in ra if k not in TIMING and not k.startswith("stages_s.")]
        assert {k: ra[k] for k in keep} == {k: rb[k] for k in keep}
    case = tmp_path / "b" / "cases" / lean.rows[0]["id"]
    assert sorted(folders.read_manifest(case)["files"]) == ["result.npz", "row.json", "summary.json"]
    back = Result.load(case)  # a result folder still, of the summary alone
    assert back["p0"] == full.rows[0]["p0"] and back.lens == {} and back.surface == {}
    again = run_sweep(load_sweep(tmp_path / "b.toml"), tmp_path / "b", workers=0, progress=False)
    assert again.computed == 0 and again.skipped == 3


def test_an_unknown_case_files_value_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="case_files = 'none': expected one of result, summary"):
        load_sweep(_write(tmp_path, SWEEP.format(files='case_files = "none"')))
    with pytest.raises(ParameterError, match="case_files"):
        Sweep.build({}, grid={"lens.E": [0.1]}, case_files="all")
