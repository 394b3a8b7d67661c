"""Hydrostatic patch test on every eye shape (docs/derivations.md D8.6).

A uniform pressure P on all of Gamma_out with u_r = 0 on the axis and u_z = 0 on the bottom
has the exact solution u = eps0 (r, z - z_b), eps0 = -P (1 - 2 nu) / E, and the stress -P I.
It lies in the isoparametric P2 space and the quadrature is exact for the polynomial part of
the patch-test integrands, so the discrete solution equals it to round-off on any mesh,
including the flat-sclera wedge and the vertical end of the average sclera.
"""
import numpy as np
import pytest

from _meshes import eye_mesh
from eyelens import geometry
from eyelens.eye import Eye

SHAPES = ["flat_cornea", "average", "steep_cornea", "flat_sclera"]
P, E = 2.5e-5, 0.2  # MPa


@pytest.fixture(scope="module", params=SHAPES)
def case(request):
    shape = geometry.eye(request.param)
    return shape, eye_mesh(shape, size=0.04)


@pytest.mark.parametrize("nu", [0.3, 0.49])
def test_uniform_pressure_gives_the_exact_linear_field(case, nu):
    shape, mesh = case
    eye = Eye(mesh, nu=nu, E=E)
    u = eye.solve(eye.load([0.0], [P], shape.R_eye))
    eps0 = -P * (1 - 2 * nu) / E
    exact = eps0 * np.c_[mesh.points[:, 0], mesh.points[:, 1] - shape.z_bottom]
    # Round-off of a Cholesky solve; the matrix condition is ~1e6 at nu = 0.49 and the
    # observed error ~1e-13, so 1e-12 leaves margin without hiding an O(h) defect (>1e-4).
    assert np.abs(u - exact).max() <= 1e-12 * np.abs(exact).max()

    S, S_eff = eye.stresses(u)
    # Constants lie in the P1 projection space: S = -P I to round-off at every node.
    assert np.abs(S[:, :3] + P).max() <= 1e-12 * P * 10  # 10: projection solve on top of the solve
    assert np.abs(S[:, 3]).max() <= 1e-11 * P
    assert S_eff.max() <= 1e-11 * P

    # The surface profile: u_n = eps0 (r n_r + (z - z_b) n_z) with n the normal of h.
    prof = eye.surface_profile(u, shape)
    assert np.all(np.diff(prof["r"]) > 0)
    nr, nz = shape.normal(np.clip(prof["r"], 0, shape.R_eye))
    un = eps0 * (prof["r"] * nr + (prof["z"] - shape.z_bottom) * nz)
    assert np.abs(prof["u_n"] - un).max() <= 1e-12 * np.abs(exact).max()


def test_strip_of_the_hydrostatic_state(case):
    """t.S.n = 0, t.S.t = -P and S_eff = 0 at every strip point, including r = 0 and R_eye."""
    shape, mesh = case
    eye = Eye(mesh, nu=0.49, E=E)
    u = eye.solve(eye.load([0.0], [P], shape.R_eye))
    r = np.linspace(0, shape.R_eye * 0.98, 60)
    st = eye.strip(u, shape, depths=[0.0, 0.01, 0.03, 0.05], r=r)
    # Only in the flat-sclera wedge do deep strip points fall below the bottom. Inside points
    # are all found; points clearly outside are NaN (within STRIP_TOL ~ 2e-2 element sizes,
    # < 1e-2 cm here, they are evaluated at the nearest boundary point).
    z = st["points"][..., 1]
    inside = z >= shape.z_bottom
    assert np.isfinite(st["S_tt"][inside]).all()
    assert np.isnan(st["S_tt"][z < shape.z_bottom - 1e-2]).all()
    assert inside.all() or (z < shape.z_bottom - 1e-2).any()  # the wedge case is exercised
    ok = np.isfinite(st["S_tt"])
    assert np.abs(st["S_tn"][ok]).max() <= 1e-11 * P
    assert np.abs(st["S_tt"][ok] + P).max() <= 1e-11 * P
    ok = np.isfinite(st["S_eff_avg"])
    assert ok[r < 0.9].all()
    assert np.abs(st["S_eff_avg"][ok]).max() <= 1e-11 * P
    # Strip points are (r, h(r)) - d n(r): the depth is the distance to the foot point.
    foot = np.c_[r, shape.h(r)]
    assert np.allclose(np.linalg.norm(st["points"][:, 2] - foot, axis=1), 0.03, rtol=0, atol=1e-14)
