"""The C++ system matrix against an independent numpy assembly, and its structure.

The numpy code below re-derives the 6-node isoparametric element, the strain vector
(eps_rr, eps_zz, u_r/r, gamma_rz), D(lambda, mu) and the r weight from docs/derivations.md D8.2, with its own
copy of Radon's degree-5 rule. On a tiny mesh with curved interior and boundary edges the two
matrices agree to round-off, and so do the load vectors of a smooth pressure.
"""
import math

import numpy as np
import pytest
import scipy.sparse as sp

from _meshes import quarter_shell
from eyelens.eye import Eye

NU, E = 0.42, 0.35


def radon7():
    """Degree-5 rule on the unit-area triangle in barycentrics (Radon 1948)."""
    s = math.sqrt(15)
    pts, w = [(1 / 3, 1 / 3, 1 / 3)], [9 / 40]
    for a, wa in (((6 - s) / 21, (155 - s) / 1200), ((6 + s) / 21, (155 + s) / 1200)):
        b = 1 - 2 * a
        pts += [(a, a, b), (a, b, a), (b, a, a)]
        w += [wa] * 3
    return np.array(pts), np.array(w)


def shape_functions(L):
    """N (6,) and dN/d(xi, eta) (6, 2) with xi = L1, eta = L2."""
    L0, L1, L2 = L
    N = np.array([L0 * (2 * L0 - 1), L1 * (2 * L1 - 1), L2 * (2 * L2 - 1), 4 * L0 * L1, 4 * L1 * L2, 4 * L2 * L0])
    dL = np.array([[-1, -1], [1, 0], [0, 1]], dtype=float)
    dN_dL = np.array([[4 * L0 - 1, 0, 0], [0, 4 * L1 - 1, 0], [0, 0, 4 * L2 - 1],
                      [4 * L1, 4 * L0, 0], [0, 4 * L2, 4 * L1], [4 * L2, 0, 4 * L0]])
    return N, dN_dL @ dL


def numpy_matrix(points, triangles, E, nu):
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    D = np.zeros((4, 4))
    D[:3, :3] = lam
    D[[0, 1, 2], [0, 1, 2]] += 2 * mu
    D[3, 3] = mu
    n = 2 * len(points)
    K = np.zeros((n, n))
    bary, w = radon7()
    for tri in triangles:
        X = points[tri]
        dofs = np.ravel(np.c_[2 * tri, 2 * tri + 1])
        Ke = np.zeros((12, 12))
        for L, wq in zip(bary, w):
            N, dN = shape_functions(L)
            J = X.T @ dN
            g = dN @ np.linalg.inv(J)               # (6, 2): d/dr, d/dz
            r = N @ X[:, 0]
            B = np.zeros((4, 12))
            B[0, 0::2] = g[:, 0]
            B[1, 1::2] = g[:, 1]
            B[2, 0::2] = N / r
            B[3, 0::2] = g[:, 1]
            B[3, 1::2] = g[:, 0]
            Ke += 0.5 * wq * np.linalg.det(J) * r * B.T @ D @ B
        K[np.ix_(dofs, dofs)] += Ke
    return K


@pytest.fixture(scope="module")
def tiny():
    mesh = quarter_shell(0.4, 1.0, h=0.35)[0]
    # Push the interior mid nodes off their chords so interior edges are curved too.
    tri = mesh.triangles
    boundary = set(np.unique(mesh.surface_edges)) | set(np.unique(mesh.inner_edges)) | \
        set(mesh.axis_nodes) | set(mesh.bottom_nodes)
    rng = np.random.default_rng(3)
    for k in np.unique(tri[:, 3:]):
        if k not in boundary:
            mesh.points[k] += rng.uniform(-0.02, 0.02, 2)
    return mesh


def core_matrix(eye):
    data, indices, indptr, shape = eye.solver.assembled_matrix()
    return sp.csc_matrix((data, indices, indptr), shape=shape).toarray()


def test_matrix_equals_independent_assembly(tiny):
    eye = Eye(tiny, nu=NU, E=E, quadrature_degree=5)
    K = core_matrix(eye)
    fixed = set(2 * np.asarray(tiny.axis_nodes)) | set(2 * np.asarray(tiny.bottom_nodes) + 1)
    free = np.array([d for d in range(2 * len(tiny.points)) if d not in fixed])
    assert np.array_equal(eye.solver.free_dofs(), free)
    K_np = numpy_matrix(tiny.points, tiny.triangles, E, NU)[np.ix_(free, free)]
    # Same arithmetic up to summation order: round-off of O(100)-term sums of O(|K|) entries.
    assert np.abs(K - K_np).max() <= 1e-13 * np.abs(K_np).max()
    assert K.shape[0] == eye.n_dofs and eye.n_dofs > 50


@pytest.mark.parametrize("degree", [4, 5, 6, 8])
def test_matrix_symmetric_positive_definite(tiny, degree):
    eye = Eye(tiny, nu=0.49, E=E, quadrature_degree=degree)
    K = core_matrix(eye)
    # Element matrices are summed as computed, not symmetrized: asymmetry is round-off.
    assert np.abs(K - K.T).max() <= 1e-14 * np.abs(K).max()
    assert np.linalg.eigvalsh(K).min() > 0


def test_unconstrained_matrix_has_only_the_axial_translation_as_null_mode(tiny):
    """Without Dirichlet rows the axisymmetric operator has exactly one zero-energy mode."""
    K = numpy_matrix(tiny.points, tiny.triangles, E, NU)
    ev = np.linalg.eigvalsh(K)
    # One eigenvalue at round-off level, the next one far above it.
    assert abs(ev[0]) < 1e-12 * ev[-1] and ev[1] > 1e-6 * ev[-1]


def test_load_equals_independent_edge_integration(tiny):
    """A smooth P(r) on the curved outer arc: fine Gauss quadrature of -int P (w.n) r ds."""
    eye = Eye(tiny, nu=NU, E=E)
    r_s = np.linspace(0, 1.0, 11)
    P_s = 1e-5 * (1 + 3 * r_s)            # linear, so the core's interpolation is exact
    f = eye.load(r_s, P_s, np.inf)
    x, w = np.polynomial.legendre.leggauss(20)
    t, w = 0.5 * (x + 1), 0.5 * w
    ref = np.zeros_like(f)
    pts = tiny.points
    for a, b, m in tiny.surface_edges:
        N = np.array([(1 - t) * (1 - 2 * t), t * (2 * t - 1), 4 * t * (1 - t)])
        dN = np.array([4 * t - 3, 4 * t - 1, 4 - 8 * t])
        X, dX = N.T @ pts[[a, b, m]], dN.T @ pts[[a, b, m]]
        normal = np.c_[dX[:, 1], -dX[:, 0]]       # (dz, -dr) dt: right of the direction a -> b
        # Orient outward without the mesh: the outer arc's normal points away from the origin.
        if np.sum(normal * X) < 0:
            normal = -normal
        P = 1e-5 * (1 + 3 * X[:, 0])
        for i, k in enumerate((a, b, m)):
            ref[2 * k] -= np.sum(w * P * X[:, 0] * N[i] * normal[:, 0])
            ref[2 * k + 1] -= np.sum(w * P * X[:, 0] * N[i] * normal[:, 1])
    # Both are exact for this degree-7 integrand: round-off only.
    assert np.abs(f - ref).max() <= 1e-14 * np.abs(ref).max()
