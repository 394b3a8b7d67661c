"""Robustness at the extremes: a representative part of bench/extremes.py (every case converges
consistently or stops with a reason, in a worker with a time limit), and the physics of the
limits: monotone and sublinear in E, the rigid eye as E -> 0, the lens shape imposed as
E -> infinity, continuity in nu up to 0.4999.
"""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import eyelens
from eyelens import Scene

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))   # the grid and its worker pool (spawned workers import it too)
import extremes  # noqa: E402

FAST = {"output.strip": False, "output.stresses": False, "output.fields": False}

# One case per kind of extreme: (case id in bench/extremes.py, expected outcome)
SUBSET = {
    "E:E=0.001,method=anderson": "converged",
    "E:E=1000.0,method=anderson": "converged",
    "E:E=1000.0,method=none": "not_converged",       # the paper's plain iteration breaks down
    "nu:nu=0.4999,E=1000": "converged",
    "tau:tau=500,E=1000": "converged",               # the stiffest lens of the grid (E tau)
    "tau:tau=10,E=0.001": "converged",               # the softest
    "tau:tau=paper,E=1000": "converged",
    "K_lens:K=0.7,z=kept,E=1000": "converged",
    "K_lens:K=1.1,z=adjusted,E=1000": "converged",
    "R_lens:R=0.6,z=kept,E=1000": "converged",
    "R_lens:R=0.75,z=adjusted,E=0.5": "converged",
    "shape:eye=flat_sclera,lens=flat,E=1000": "converged",
    "hetero:nu=0.4999,E=1000": "converged",
    "hetero:eye=flat_sclera,E=0.5": "refused",       # the field is not defined there
    "mesh:size=0.2,E=0.5": "refused",                # too coarse for the spline of H
    "mesh:size=0.1,E=50": "refused",                 # nodes farther apart than the knots of H
    "mesh:size=0.05,E=0.5": "converged",
    "mesh:size=0.05,E=1000": "converged",
}


@pytest.fixture(scope="module")
def subset_rows():
    by_id = {c.id: c for c in extremes.cases()}
    chosen = [by_id[i] for i in SUBSET]
    # 120 s per case: the slowest of these takes ~1 s; a hang must not stall the suite.
    rows = extremes.run_all(chosen, workers=2, timeout=120.0, log=lambda m: None)
    return {r["id"]: r for r in rows}


def test_grid_has_the_required_extent():
    cl = extremes.cases()
    assert len(cl) >= 500 and len({c.id for c in cl}) == len(cl)
    assert len(extremes.E_RATIOS) >= 13 and min(extremes.E_RATIOS) == 1e-3 and max(extremes.E_RATIOS) == 1e3
    assert extremes.NUS[-1] == 0.4999 and min(extremes.TAUS) == 10 and max(extremes.TAUS) == 500
    assert min(extremes.K_LENS) == 0.70 and max(extremes.K_LENS) == 1.10
    assert extremes.MESH_SIZES[0] == 0.2 and extremes.MESH_SIZES[-1] == 2e-4   # the scene's mesh.size range


@pytest.mark.parametrize("case_id", list(SUBSET))
def test_case_outcome(subset_rows, case_id):
    row = subset_rows[case_id]
    assert row["outcome"] == SUBSET[case_id], (row["outcome"], row.get("detail"))
    if row["outcome"] == "refused":
        assert "=" in row["detail"]                               # names the key and its value
    if row["outcome"] == "not_converged":
        assert "relative change max(du, dp) by iteration" in row["detail"]


def test_strain_warning_marks_the_stiff_cases(subset_rows):
    # eye strain ~9 % at E = 1000 (tau 100 um), 2.6e-7 at E = 1e-3: only the first is warned.
    assert "small-strain" in subset_rows["E:E=1000.0,method=anderson"]["warnings"]
    assert subset_rows["E:E=0.001,method=anderson"]["warnings"] == ""


E_SERIES = [1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0]


@pytest.fixture(scope="module")
def e_series():
    return [eyelens.solve(Scene({}, **FAST, **{"lens.E": 0.2 * e})) for e in E_SERIES]


def test_displacement_grows_with_E_and_saturates(e_series):
    assert all(r.converged for r in e_series)
    un = np.array([r["un_abs_max"] for r in e_series])
    umax = np.array([r["u_max"] for r in e_series])
    assert np.all(np.diff(un) > 0) and np.all(np.diff(umax) > 0)
    # Sublinear: u/E never grows. In the linear regime it is constant up to the coupling's O(E)
    # correction and the 1e-6 stopping tolerance, hence the 1e-5 allowance.
    per_E = un / np.array(E_SERIES)
    assert np.all(per_E[1:] <= per_E[:-1] * (1 + 1e-5))
    # ... and a stiff lens saturates it: a decade of E gives far less than a decade of u.
    assert un[-1] / un[-2] < 3
    # The lens stretches less on a softer eye: Sigma - 1 falls with E.
    assert np.all(np.diff([r["Sigma"] for r in e_series]) < 0)


def test_soft_lens_tends_to_the_rigid_eye():
    rigid = eyelens.solve({"eye": {"model": "rigid"}, "lens": {"E": 0.1}})
    p_rigid = rigid.lens["p"] / 0.1                       # p is proportional to E_lens
    d = []
    for e in (0.1, 0.01, 0.001):
        r = eyelens.solve(Scene({}, **FAST, **{"lens.E": 0.2 * e}))
        d.append(np.abs(r.lens["p"] / (0.2 * e) - p_rigid).max() / np.abs(p_rigid).max())
    # p = p_rigid + E p_1 + O(E^2): the distance falls tenfold per decade; O(E^2) is < 1 % of
    # it for E <= 0.1 (measured 10.0 and 9.99), so 5 % is a safe band.
    assert d[0] / d[1] == pytest.approx(10, rel=0.05) and d[1] / d[2] == pytest.approx(10, rel=0.05)
    assert d[2] < 1e-5


def _shape_distance(r, s_max):
    """Distance between the deformed lens posterior (R(s), H(R(s))) and the reference curve
    (s, g(s)) moved up by the apex displacement, over lens reference radii s <= s_max."""
    L = r.lens
    m = L["s"] <= s_max
    return float(np.max(np.hypot(L["eta_r"][m], L["eta_z"][m] - L["eta_z"][0])))


def test_stiff_lens_imposes_its_shape_on_the_eye():
    """As E -> infinity the lens no longer stretches, so the eye under it takes the lens shape.

    The distance falls like 1/E under the lens, except in a boundary layer at the free lens edge:
    there the eye must be pulled ~0.2 mm to meet an unstretched lens, and the pressure
    concentrates (a rigid-punch edge). The layer is about one tension length wide, lambda_c =
    2 pi 2 (1 - nu^2) N / E_eye = 0.17 cm at E = 1000 (docs/derivations.md D10.3, N the apex membrane tension),
    so the 1/E decay is measured on s <= 0.5 cm = R_lens - 0.2 cm; over the whole lens the
    distance must still decrease.
    """
    Es = (1.0, 10.0, 100.0, 1000.0, 5000.0)
    rs = [eyelens.solve(Scene({}, **FAST, **{"lens.E": 0.2 * e})) for e in Es]
    assert all(r.converged for r in rs)
    inner = [_shape_distance(r, 0.5) for r in rs]
    whole = [_shape_distance(r, 0.7) for r in rs]
    assert np.all(np.diff(inner) < 0) and np.all(np.diff(whole) < 0)
    # 1/E would be slope -1 (measured -0.92 between 1000 and 5000); -0.75 leaves room for
    # the edge layer's tail without accepting a distance that stalls.
    slope = math.log(inner[-1] / inner[-2]) / math.log(Es[-1] / Es[-2])
    assert slope < -0.75
    # The apex strain Sigma - 1 = eps_theta(0) vanishes like 1/E as well.
    assert (rs[-1]["Sigma"] - 1) / (rs[-2]["Sigma"] - 1) < 0.3


@pytest.mark.parametrize("E", [0.5, 50.0])
def test_continuous_in_nu_up_to_04999(E):
    keys = ("un_abs_max", "un_max_inward_center", "p0", "S_abs_max")
    vals = []
    for nu in (0.49, 0.499, 0.4999):
        r = eyelens.solve(Scene({}, **{"output.strip": False, "lens.E": 0.2 * E, "eye.nu": nu}))
        assert r.converged
        vals.append(np.array([r[k] for k in keys]))
    assert np.all(np.isfinite(vals))
    # Smooth in nu at nu = 1/2 (no locking, bench/locking.py): f(nu) = f(1/2) + c (1/2 - nu) + ...,
    # so the step 0.499 -> 0.4999 is a tenth of 0.49 -> 0.499; 0.2 allows the quadratic term.
    step1, step2 = np.abs(vals[1] - vals[0]), np.abs(vals[2] - vals[1])
    assert np.all(step2 <= 0.2 * step1 + 1e-12 * np.abs(vals[2]))


@pytest.mark.parametrize("E", [50.0, 100.0])
def test_knot_spacing_leaves_the_displacement(E):
    """The smoothing of H is a numerical device (docs/derivations.md D10.3): halving its knot spacing must not
    move the headline displacements. This holds up to E = 100; at E = 1000 the inward centre
    displacement moves by 1.2 % and local pressure extremes and stress maxima by 10-30 %
    (docs/robustness.md), where the strain warning already flags the answer."""
    a, b = (eyelens.solve(Scene({}, **FAST, **{"lens.E": 0.2 * E, "solver.knot_spacing": k})) for k in (0.04, 0.02))
    assert a.converged and b.converged
    # Measured <= 0.02 % (E = 50, 100); the bar for headline numbers is 1 %.
    for k in ("un_abs_max", "un_max_inward_center", "u_max", "p0"):
        assert a[k] == pytest.approx(b[k], rel=1e-2), k
