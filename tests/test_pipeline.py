"""The coupled solver end to end: the paper's baseline, its limits, results on disk, the CLI.

Paper numbers: Carichino et al., section "Homogeneous eye model"; cross-check numbers: docs/derivations.md D16.3.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

import eyelens
from eyelens import Scene
from eyelens.result import Result
from eyelens.scene import scenes_dir

UM = 1e4
PAPER = Scene.from_toml(scenes_dir() / "paper" / "baseline.toml")  # printed limbus, plain fixed point


@pytest.fixture(scope="module")
def base():
    return eyelens.solve(PAPER)


@pytest.fixture(scope="module")
def base_c2():
    return eyelens.solve(PAPER.replace(**{"eye.limbus": "c2"}))


def test_baseline_converges_like_the_paper(base):
    # Paper: "converges in 4-10 iterations" with eps = 1e-6 and the plain staggered iteration.
    assert base.converged and 4 <= base["iterations"] <= 10
    du, dp = base.history["du"], base.history["dp"]
    assert max(du[-1], dp[-1]) < 1e-6 and len(du) == base["iterations"] - 1  # measured from n = 2


@pytest.mark.parametrize("mode", ["paper", "c2"])
def test_baseline_surface_displacements(mode, base, base_c2):
    s = (base if mode == "paper" else base_c2).summary
    # The paper rounds to two digits and the two limbus modes differ by ~1 % (docs/derivations.md D16.3): 5 %.
    assert s["un_max_inward_center"] * UM == pytest.approx(0.53, rel=0.05)
    assert s["un_max_outward_limbus"] * UM == pytest.approx(0.26, rel=0.05)
    # The paper's 0.048 um edge dip is not reproduced (docs/derivations.md D16.3: 0.027-0.028 um); we test our
    # documented value: a dip exists and is 0.02-0.035 um.
    assert 0.02 < s["un_max_inward_edge"] * UM < 0.035
    assert s["u_max"] * UM < 0.6


def test_baseline_pressure_and_stresses(base):
    L, s = base.lens, base.summary
    assert -8e-5 <= L["p"].min() and L["p"].max() <= 6e-5  # the paper's range over all shapes
    limbus = (L["s"] > 0.45) & (L["s"] < 0.65)
    assert s["p0"] > 0 and s["p_edge"] > 0 and L["p"][limbus].max() < 0 < L["p"][~limbus & (L["s"] < 0.4)].min()
    # "magnitudes of the stresses are less than 4e-5 MPa": ours 4.2e-5 nodal (docs/derivations.md D16.3: 4.2e-5 at
    # centroids) -- of that order; a factor-2 window catches a missing hoop term or r-weight.
    assert 2e-5 < s["S_abs_max"] < 8e-5
    # The deformed lens edge, where p jumps to zero, moves out to R ~ 0.7213 (docs/derivations.md D9).
    assert s["R_lens_edge"] == pytest.approx(0.7213, abs=5e-4)


def test_baseline_is_mesh_converged(base):
    # docs/derivations.md D15: u identical to 1e-4 um between 913 and 2969 vertices; 0.5 % is the bar.
    fine = eyelens.solve(PAPER.replace(**{"mesh.size": base.scene["mesh"]["size"] * 0.6, "output.strip": False}))
    assert fine.summary["n_vertices"] > 1.5 * base.summary["n_vertices"]
    for k in ("un_max_inward_center", "un_max_outward_limbus", "p0", "p_min", "p_edge", "Sigma"):
        assert fine.summary[k] == pytest.approx(base.summary[k], rel=5e-3), k


def test_soft_lens_limit_is_the_rigid_eye():
    rigid = eyelens.solve({"eye": {"model": "rigid"}, "lens": {"E": 1e-5}})
    soft = eyelens.solve({"lens": {"E": 1e-5}, "output": {"stresses": False}})
    # u ~ E_lens/E_eye = 5e-5 of the baseline: H - h ~ 3e-9 cm, so Sigma moves by ~1e-9.
    assert soft["Sigma"] == pytest.approx(rigid["Sigma"], rel=1e-8)
    assert np.max(np.abs(soft.lens["p"] - rigid.lens["p"])) < 1e-6 * np.max(np.abs(rigid.lens["p"]))


def test_displacement_is_linear_in_E_for_small_ratios():
    a = eyelens.solve({"lens": {"E": 2e-4}, "output": {"stresses": False}})
    b = eyelens.solve({"lens": {"E": 4e-4}, "output": {"stresses": False}})
    # The coupling's nonlinearity is O(E^2): at E = 1e-3 the ratio departs from 2 by ~1e-5.
    assert b["un_abs_max"] / a["un_abs_max"] == pytest.approx(2.0, rel=1e-4)


def test_eye_modulus_only_enters_through_the_ratio():
    a = eyelens.solve({"lens": {"E": 0.2}, "eye": {"E": 0.4}, "output": {"strip": False}})
    b = eyelens.solve({"lens": {"E": 0.1}, "eye": {"E": 0.2}, "output": {"strip": False}})
    # docs/derivations.md D8.6: u = u(E) exactly; stresses scale with E_eye.
    assert a["un_abs_max"] == pytest.approx(b["un_abs_max"], rel=1e-9)
    assert a["S_abs_max"] == pytest.approx(2 * b["S_abs_max"], rel=1e-9)


def test_smoothing_scale_effect_is_small():
    # docs/derivations.md D10.3: u insensitive to the knot spacing (< 0.02 % at E = 50); p(0) moves ~1 % there.
    kw = {"lens": {"E": 2.0}, "output": {"stresses": False}}
    a = eyelens.solve({**kw, "solver": {"knot_spacing": 0.04}})
    b = eyelens.solve({**kw, "solver": {"knot_spacing": 0.02}})
    assert a["un_abs_max"] == pytest.approx(b["un_abs_max"], rel=1e-3)
    assert a["p0"] == pytest.approx(b["p0"], rel=1e-2)


def test_heterogeneous_baseline_moves_microns():
    r = eyelens.solve(Scene.from_toml(scenes_dir() / "paper" / "heterogeneous.toml").replace(**{"output.strip": False}))
    # Paper: about 4 um in the cornea; docs/derivations.md D16.3: 3.44 um at r = 0.
    assert r.converged and 2.5 < r["un_max_inward_center"] * UM < 4.5


def test_save_load_round_trip(base, tmp_path):
    folder = base.save(tmp_path / "res")
    back = Result.load(folder)
    assert back.summary == json.loads(json.dumps(base.summary))
    for g in ("lens", "surface", "fields", "strip", "history"):
        mine, theirs = getattr(base, g), getattr(back, g)
        assert set(mine) == set(theirs)
        for k in mine:
            np.testing.assert_array_equal(np.asarray(mine[k]), theirs[k])
    import meshio

    m = meshio.read(folder / "fields.vtu")
    np.testing.assert_array_equal(m.points[:, :2], base.fields["points"])
    np.testing.assert_array_equal(m.point_data["S_eff"], base.fields["S_eff"])


def test_rigid_scene_runs_no_finite_elements():
    r = eyelens.solve({"eye": {"model": "rigid"}})
    assert r["n_vertices"] == 0 and r.summary["stages_s"]["mesh"] == 0.0 and not r.fields


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "eyelens.cli", *args], capture_output=True, text=True)


def test_cli_run_writes_the_result_folder(tmp_path):
    p = _cli("run", "--out", str(tmp_path / "o"), "--quiet", "--set", "output.strip=false", "--accuracy", "fast")
    assert p.returncode == 0, p.stderr
    for f in ("summary.json", "lens_profile.csv", "surface_profile.csv", "result.npz", "fields.vtu",
              "standard.png", "stresses.png"):
        assert (tmp_path / "o" / f).stat().st_size > 0, f
    assert "max inward u_n" in p.stdout


@pytest.mark.parametrize("args, code, key", [
    (["run", "--set", "lens.E=-1"], 2, "lens.E"),
    (["run", "--set", "lens.Young=1"], 2, "lens.Young"),
    (["run", "/nonexistent.toml"], 2, "nonexistent"),
])
def test_cli_bad_input_is_one_line(args, code, key, tmp_path):
    p = _cli(*args, "--out", str(tmp_path / "o"))
    assert p.returncode == code
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in p.stderr


def test_cli_geometry_draws_the_input_figures(tmp_path):
    p = _cli("geometry", "--out", str(tmp_path / "g"), "--set", "mesh.size=0.02")
    assert p.returncode == 0, p.stderr
    for f in ("eye_geometry.png", "thickness.png", "mesh.png", "modulus.png"):
        assert (tmp_path / "g" / f).stat().st_size > 10_000, f
    assert "vertices" in p.stdout
