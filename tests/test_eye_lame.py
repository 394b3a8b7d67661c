"""Verification against Lame's thick spherical shell (homogeneous and two-layer).

The meridian quarter a <= rho <= b of a hollow sphere under inner pressure p_a and outer
pressure p_b, with u_r = 0 on the axis and u_z = 0 on the equatorial plane (exact symmetry
conditions, zero shear natural), has the radial displacement u_rho = A rho + B / rho^2 in each
layer. The P2 isoparametric solution converges at rate 3 in L2 and 2 in the energy norm.
"""
import numpy as np
import pytest

from _meshes import quarter_shell
from eyelens import _core
from eyelens.eye import Eye

a, b, c = 0.5, 1.0, 0.75
p_a, p_b = 2e-3, 1e-3      # MPa
NU = 0.3                   # away from incompressibility: the rates are then clean


def lame_layers(E_layers, radii, nu):
    """(A_i, B_i) of u_rho = A rho + B/rho^2 in each layer: traction BCs, continuity of u, S_rho."""
    n = len(E_layers)
    K3, mu = [], []
    for E in E_layers:
        lam, m = _core.lame(E, nu)
        K3.append(3 * lam + 2 * m)
        mu.append(m)
    M = np.zeros((2 * n, 2 * n))
    rhs = np.zeros(2 * n)
    M[0, 0:2] = K3[0], -4 * mu[0] / radii[0] ** 3
    rhs[0] = -p_a
    M[1, 2 * n - 2:] = K3[-1], -4 * mu[-1] / radii[-1] ** 3
    rhs[1] = -p_b
    for i in range(n - 1):
        rho = radii[i + 1]
        M[2 + 2 * i, 2 * i:2 * i + 4] = rho, 1 / rho**2, -rho, -1 / rho**2
        M[3 + 2 * i, 2 * i:2 * i + 4] = K3[i], -4 * mu[i] / rho**3, -K3[i + 1], 4 * mu[i + 1] / rho**3
    return np.linalg.solve(M, rhs).reshape(n, 2)


def exact(x, AB, radii):
    """u (q, 2) and strains (eps_rr, eps_zz, eps_tt, gamma_rz) (q, 4) at points x."""
    r, z = x[:, 0], x[:, 1]
    rho = np.hypot(r, z)
    layer = np.searchsorted(radii[1:-1], rho)
    A, B = AB[layer, 0], AB[layer, 1]
    f, fp = A + B / rho**3, -3 * B / rho**4          # u = f(rho) (r, z)
    u = np.c_[f * r, f * z]
    eps = np.c_[f + r * r * fp / rho, f + z * z * fp / rho, f, 2 * r * z * fp / rho]
    return u, eps


def D_matrix(E, nu):
    lam, mu = _core.lame(E, nu)
    D = np.full((3, 3), lam) + 2 * mu * np.eye(3)
    return np.block([[D, np.zeros((3, 1))], [np.zeros((1, 3)), np.array([[mu]])]])


def errors(mesh, E, AB, radii):
    """(n_dofs, L2 error, energy error) of the FE solution, r-weighted, at the quadrature points."""
    eye = Eye(mesh, nu=NU, E=E)
    f = eye.load([0.0], [p_b], np.inf) + eye.solver.boundary_pressure_load(mesh.inner_edges, [0.0], [p_a], np.inf)
    u = eye.solve(f)
    s = eye.solver
    x, w = s.quadrature_points(), s.quadrature_weights()
    ue, ee = exact(x, AB, radii)
    du = s.interpolate_at_quadrature(u) - ue
    de = s.strains_at_quadrature(u) - ee
    Eq = s.modulus_at_quadrature()
    D1 = D_matrix(1.0, NU)
    energy = np.einsum("qi,ij,qj->q", de, D1, de) * Eq
    return eye.n_dofs, np.sqrt(w @ np.sum(du * du, axis=1)), np.sqrt(w @ energy)


def rates(errs):
    """Observed orders from successive uniform refinements (h halves each time)."""
    e = np.array(errs)
    assert np.allclose(e[1:, 0] / e[:-1, 0], 4, rtol=0.1)  # uniform splitting: dofs x4
    return np.log2(e[:-1, 1] / e[1:, 1]), np.log2(e[:-1, 2] / e[1:, 2])


@pytest.fixture(scope="module")
def shells():
    return quarter_shell(a, b, h=0.12, refinements=(0, 1, 2, 3, 4))


def test_homogeneous_shell_converges_at_rates_3_and_2(shells):
    E = 1.0
    radii = np.array([a, b])
    AB = lame_layers([E], radii, NU)
    errs = [errors(m, E, AB, radii) for m in shells]
    l2, en = rates(errs)
    print("L2 rates", l2, "energy rates", en)
    # Four refinements, each rate within 0.2 of the theory (P2: h^3 in L2, h^2 in energy).
    assert len(l2) >= 4
    assert np.all(np.abs(l2 - 3) <= 0.2), l2
    assert np.all(np.abs(en - 2) <= 0.2), en
    # Absolute sanity: the finest error is small against the solution (|u| ~ 1e-3 cm).
    assert errs[-1][1] < 1e-9


def test_two_layer_shell_with_modulus_at_quadrature_points():
    """Piecewise E (inner 0.2, outer 1.0 MPa) on a mesh conforming to rho = c."""
    E_in, E_out = 0.2, 1.0
    radii = np.array([a, c, b])
    AB = lame_layers([E_in, E_out], radii, NU)
    meshes = quarter_shell(a, b, h=0.12, refinements=(0, 1, 2, 3), c=c)

    def E(r, z):
        return np.where(np.hypot(r, z) < c, E_in, E_out)

    errs = []
    for m in meshes:
        eye = Eye(m, nu=NU, E=E)
        # Quadrature points sit O(h) inside the elements, the P2 interface O(h^3) off the circle:
        # sampling E by rho classifies every point by its element's region.
        q = eye.quadrature_points
        region = np.repeat(m.region, eye.solver.points_per_element)
        assert np.array_equal(np.hypot(q[:, 0], q[:, 1]) >= c, region == 1)
        errs.append(errors(m, E, AB, radii))
    l2, en = rates(errs)
    print("two-layer L2 rates", l2, "energy rates", en)
    # The exact solution is smooth in each layer and the mesh conforms: full P2 rates.
    assert np.all(np.abs(l2 - 3) <= 0.2), l2
    assert np.all(np.abs(en - 2) <= 0.2), en
    # The layered solution differs from a homogeneous one by far more than the error.
    hom = lame_layers([E_out], np.array([a, b]), NU)
    m = meshes[-1]
    eye = Eye(m, nu=NU, E=E)
    f = eye.load([0.0], [p_b], np.inf) + eye.solver.boundary_pressure_load(m.inner_edges, [0.0], [p_a], np.inf)
    u = eye.solve(f)
    ue, _ = exact(m.points, AB, radii)
    uh, _ = exact(m.points, hom, np.array([a, b]))
    assert np.abs(u - ue).max() < 1e-3 * np.abs(ue - uh).max()
