"""Units in every column name, the same in every file and frame; people's units (µm, Pa with
mmHg) on the console; tables of an earlier version still read; grid sweeps as xarray Datasets."""
from __future__ import annotations

import sys

import numpy as np
import pytest
from _sweeps import fake_case

import eyelens
from eyelens import cli, units
from eyelens.errors import ParameterError
from eyelens.scene import KEYS
from eyelens.sweep import Sweep, column_name, read_table, run_sweep, table_dataset, table_frame
from eyelens.sweep.table import column_unit

MMHG_PA = 133.322387415  # BS 350; an independent copy, so that a wrong constant in units fails


def test_every_name_reads_back_from_its_column():
    names = [k.name for k in KEYS] + list(units.UNITS) + list(units.QUANTITIES)
    names += ["stages_s.mesh", "provenance.git_commit", "status", "time_s", "n_S_eff_max"]
    # The one documented pair sharing a column: lens.thickness.tau (µm) and lens.thickness.tau_um.
    shared = {"lens.thickness.tau_um"}
    for n in names:
        col = column_name(n)
        assert col.isascii(), col
        if n not in shared:
            assert units.name_of(col, column_unit) == n, (n, col)
    assert column_name("lens.thickness.tau") == column_name("lens.thickness.tau_um") == "lens.thickness.tau_um"


@pytest.mark.parametrize("name, unit, column", [
    ("u_n", None, "u_n_cm"), ("p", None, "p_MPa"), ("H_2", None, "H_2_per_cm"), ("H_1", None, "H_1"),
    ("lens.E", "MPa", "lens.E_MPa"), ("lens.thickness.tau", "um", "lens.thickness.tau_um"),
    ("eye.nu", "-", "eye.nu"), ("wall_s", None, "wall_s"), ("stages_s.mesh", None, "stages_s.mesh"),
    ("S_eff_max", None, "S_eff_max_MPa"), ("un_max_inward_center", None, "un_max_inward_center_cm")])
def test_the_column_rule(name, unit, column):
    assert units.column(name, unit) == column


def test_result_files_name_their_units(tmp_path):
    r = eyelens.solve({"accuracy": "fast", "output": {"vtu": False, "figures": False}})
    folder = r.save(tmp_path / "r")
    lens = (folder / "lens_profile.csv").read_text().splitlines()[0].split(",")
    surf = (folder / "surface_profile.csv").read_text().splitlines()[0].split(",")
    assert surf == ["r_cm", "u_r_cm", "u_z_cm", "u_n_cm", "u_abs_cm"]
    assert lens[:3] == ["s_cm", "R_cm", "T_cm"] and "p_MPa" in lens and "p_fd_MPa" in lens
    assert "H_1" in lens and "H_2_per_cm" in lens
    # values stay in the model's units: the file's u_n is the result's (cm), to its 10 digits
    data = np.loadtxt(folder / "surface_profile.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 3], r.surface["u_n"], rtol=1e-9, atol=1e-20)


@pytest.fixture
def grid(tmp_path):
    sw = Sweep.build({}, grid={"lens.E": [0.1, 0.2, 0.3], "lens.thickness.tau": [80.0, 120.0]})
    return run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False), tmp_path / "o"


def test_the_sweep_table_names_its_units_and_reads_back_by_name(grid):
    run, out = grid
    head = (out / "table.csv").read_text().splitlines()[0].split(",")
    assert head[:4] == ["index", "id", "lens.E_MPa", "lens.thickness.tau_um"]
    assert {"S_eff_max_MPa", "p_min_MPa", "wall_s", "stages_s.lens", "converged"} <= set(head)
    rows = read_table(out / "table.csv")
    assert [r["lens.E"] for r in rows] == [0.1, 0.1, 0.2, 0.2, 0.3, 0.3]
    assert [r["S_eff_max"] for r in rows] == [r["S_eff_max"] for r in run.rows]


def test_a_table_of_an_earlier_version_reads_by_its_old_names(grid):
    _, out = grid
    lines = (out / "table.csv").read_text().splitlines()
    old = [units.name_of(h, column_unit) for h in lines[0].split(",")]  # the headers before units
    assert {"lens.E", "lens.thickness.tau", "S_eff_max", "wall_s", "status"} <= set(old)
    (out / "old.csv").write_text("\n".join([",".join(old), *lines[1:]]) + "\n")
    assert read_table(out / "old.csv") == read_table(out / "table.csv")


def test_table_frame_and_dataset(grid):
    pytest.importorskip("pandas")
    pytest.importorskip("xarray")
    run, out = grid
    df = table_frame(run)
    assert list(df.columns) == (out / "table.csv").read_text().splitlines()[0].split(",")
    assert table_frame(out).equals(table_frame(out / "table.csv"))
    ds = table_dataset(out)
    assert set(ds.sizes.items()) == {("lens.E_MPa", 3), ("lens.thickness.tau_um", 2)}
    assert ds["S_eff_max_MPa"].attrs["units"] == "MPa" and ds["lens.E_MPa"].attrs["units"] == "MPa"
    for r in run.rows:  # every case at its grid point
        at = ds.sel({"lens.E_MPa": r["lens.E"], "lens.thickness.tau_um": r["lens.thickness.tau"]})
        assert float(at["S_eff_max_MPa"]) == r["S_eff_max"] and str(at["id"].values) == r["id"]


def test_a_zipped_sweep_is_not_a_grid(tmp_path):
    pytest.importorskip("xarray")
    sw = Sweep.build({}, zips=[{"lens.E": [0.1, 0.2, 0.3], "lens.thickness.tau": [80.0, 100.0, 120.0]}])
    run = run_sweep(sw, tmp_path / "o", case_fn=fake_case, workers=0, progress=False)
    with pytest.raises(ParameterError, match="not a full grid of lens.E, lens.thickness.tau .9 points.*table_frame"):
        table_dataset(run)


def test_without_xarray_one_line_names_the_extra(grid, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"^xarray .*pip install 'eyelens\[frames\]'$"):
        table_dataset(grid[1])


def test_people_read_um_and_pa_with_mmhg():
    assert units.pressure_text(MMHG_PA * 1e-6) == "133 Pa (1.0 mmHg)"
    assert units.text("p_min", -3.9e-5) == "-39.0 Pa (-0.29 mmHg)"
    assert units.text("S_eff_max", 2.75e-5) == "27.5 Pa"  # a stress: no mmHg
    assert units.text("un_max_outward_limbus", 2.6e-5) == "0.260 µm"
    assert units.text("converged", True) == "True" and units.text("iterations", 4) == "4"


def test_the_run_table_shows_um_and_pa_not_mpa():
    s = eyelens.solve({"accuracy": "fast", "output": {"fields": False, "stresses": False}}).summary
    table = cli.headline_table(s)
    assert "MPa" not in table and " um" not in table
    lines = {line[:38].strip(): line[38:].strip() for line in table.splitlines()}
    assert lines["p(0)"] == f"{1e6 * s['p0']:.2f} Pa ({1e6 * s['p0'] / MMHG_PA:.2f} mmHg)"  # 30.27 Pa: 4 digits
    assert lines["max inward u_n, r <= 0.4 cm"] == f"{1e4 * s['un_max_inward_center']:.4f} µm"


def test_an_ascii_console_gets_um_not_a_traceback(monkeypatch):
    import io

    summary = {"converged": True, "p0": 3.03e-5, "un_max_inward_center": 5.4e-5}
    assert "0.5400 µm" in cli.headline_table(summary)
    monkeypatch.setattr(sys, "stdout", io.TextIOWrapper(io.BytesIO(), encoding="ascii"))
    table = cli.headline_table(summary)
    assert "0.5400 um" in table and table.isascii()
