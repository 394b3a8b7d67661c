"""Smoke and verification tests of the peer pipeline in bench/peer (FreeFem++ + scipy).

The peer is a benchmark, not the product, but its numbers are compared with eyelens's, so its
parts are checked against exact solutions and docs/derivations.md D16 (and the exact results of D7, D8.6). Tests that need FreeFem++ skip cleanly
when it is not on PATH. Speed is never asserted here (bench/peer_freefem.py measures it).
"""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from eyelens.geometry import Thickness, eye, lens  # noqa: E402
from peer import ffmesh, shapes  # noqa: E402
from peer.coupling import normal_displacement, run  # noqa: E402
from peer.freefem_eye import FreeFemEye, find_freefem  # noqa: E402
from peer.lens import Lens  # noqa: E402
from peer.spline import EvenSpline  # noqa: E402

needs_freefem = pytest.mark.skipif(find_freefem() is None, reason="FreeFem++ not on PATH")
SIGMA = 0.49


@pytest.fixture(scope="module")
def surface():
    return shapes.Surface(eye("average"))


@pytest.fixture(scope="module")
def rigid(surface):
    L = Lens(surface, shapes.Posterior(lens("average")), shapes.Thickness(Thickness.constant(100)),
             0.1, SIGMA, np.linspace(0.0, 0.7, 701))
    return L.solve()


# -- geometry: the peer re-evaluates h itself -----------------------------------------------
def test_surface_matches_eyelens_geometry(surface):
    r = np.linspace(0.0, 1.19, 400)
    ref = eye("average").eval(r)
    mine = np.array([surface.jet(x) for x in r]).T
    # Same closed forms in a different evaluation order: agreement to rounding (h'' ~ 5 cm^-1).
    for a, b in zip(ref, mine):
        assert np.max(np.abs(a - b)) < 1e-12


# -- lens (scipy) -----------------------------------------------------------------------------
def test_rigid_lens_reproduces_notes(rigid):
    # docs/derivations.md D16.1 (C2 mode): Sigma = 1.0060004539 from DOP853 at rtol 1e-12; ours runs at
    # rtol 1e-10, so agreement to ~1e-9 is what the integration error allows.
    assert rigid.Sigma == pytest.approx(1.0060004539, abs=1e-9)
    # docs/derivations.md D16.1: R_lens(0.7) = 0.721441, eta_r(0.55) = -160.05 um (printed to these digits).
    assert rigid.R_edge == pytest.approx(0.721441, abs=1e-6)
    assert (rigid.R[550] - 0.55) * 1e4 == pytest.approx(-160.05, abs=0.01)


def test_rigid_pressure_limits_are_the_closed_forms(rigid):
    # p(0) is set from docs/derivations.md D7.2; the r = 0.001 value of the exact formula must approach it:
    # the relative slope of p near 0 is O(r^2), so 1e-5 relative at r = 1e-3 is generous.
    assert rigid.p[1] == pytest.approx(rigid.p[0], rel=1e-5)
    # docs/derivations.md D7.3: p_edge = -s(R_e) E tau eta_r / (R (R - sigma eta_r)); exact up to the ODE error.
    h1 = shapes.Surface(eye("average")).jet(rigid.R_edge)[1]
    s = h1 / np.sqrt(1 + h1 * h1)
    eta = rigid.R_edge - 0.7
    p_edge = -s * 0.1 * 0.01 * eta / (0.7 * (0.7 - SIGMA * eta))
    assert rigid.p[-1] == pytest.approx(p_edge, rel=1e-7)
    assert p_edge == pytest.approx(2.6707e-5, rel=1e-4)  # docs/derivations.md D16.1, printed to 5 digits


def test_suction_pressure_has_no_net_vertical_force(rigid):
    # docs/derivations.md D7.4: int p R dR = 0 exactly; the trapezoid rule on the 0.001 grid leaves <= 2.1e-4.
    net = np.trapezoid(rigid.p * rigid.R, rigid.R)
    assert abs(net) / np.trapezoid(np.abs(rigid.p) * rigid.R, rigid.R) < 2.1e-4


# -- even LSQ spline ------------------------------------------------------------------------------
def test_even_spline_reproduces_even_functions_in_its_space():
    # a + b R^2 is an even cubic spline on any knots: the LSQ fit must return it to rounding.
    R = np.sort(np.random.default_rng(1).uniform(0, 0.95, 400))
    f = 2e-5 - 3e-5 * R**2
    sp = EvenSpline(R, f, spacing=0.04)
    for x in (0.0, 0.1234, 0.5, 0.9):
        v, d1, d2 = sp.jet(x)
        assert v == pytest.approx(2e-5 - 3e-5 * x * x, abs=1e-16)
        assert d1 == pytest.approx(-6e-5 * x, abs=1e-14)
        assert d2 == pytest.approx(-6e-5, abs=1e-12)


def test_even_spline_is_even_for_any_data():
    R = np.linspace(0, 0.95, 300)
    y = np.sin(20 * R) * 1e-5
    sp = EvenSpline(R, y, spacing=0.04)
    # delta'(0) = 0 as the lens series needs (docs/derivations.md D5.1); rounding in the PPoly conversion only.
    slope = max(abs(sp.d1(x)) for x in R)
    assert abs(sp.jet(0.0)[1]) < 1e-12 * slope
    x = np.linspace(0, 0.96, 97)
    # symmetric coefficients: even up to the rounding of de Boor's recursion (values ~1e-5)
    assert np.max(np.abs(sp.bspline(-x) - sp.bspline(x))) < 1e-19


# -- mesh files ---------------------------------------------------------------------------------
@needs_freefem
def test_dev_mesh_round_trip_and_labels(surface, tmp_path):
    m = ffmesh.dev_mesh(surface, tmp_path, size=0.03)
    path = ffmesh.write_msh(m, tmp_path / "m.msh")
    back = ffmesh.read_msh(path)
    assert np.array_equal(back.triangles, m.triangles) and np.array_equal(back.edge_labels, m.edge_labels)
    assert np.max(np.abs(back.points - m.points)) < 1e-15
    p = m.points
    axis = m.edges[m.edge_labels == ffmesh.AXIS]
    bottom = m.edges[m.edge_labels == ffmesh.BOTTOM]
    # FreeFem's savemesh prints 12 significant digits: coordinates are exact to ~1e-12 cm.
    assert np.all(p[axis, 0] == 0.0)
    assert np.max(np.abs(p[bottom, 1] - surface.h(surface.R_eye))) < 1e-11
    q = p[m.surface_vertices()]
    graph = q[:, 0] <= surface.r_s
    assert np.max(np.abs(q[graph, 1] - surface.h_vec(q[graph, 0]))) < 1e-11
    # on the sclera, which turns vertical, measure the distance to the circle instead
    dist = np.hypot(q[~graph, 0], q[~graph, 1] - surface.z_s) - surface.R_s
    assert np.max(np.abs(dist)) < 1e-11


def test_from_triangulation_orients_and_labels():
    pts = np.array([[0, -1], [1, -1], [0, 0], [1, -0.5]], float)
    tri = np.array([[0, 2, 1], [1, 2, 3]])  # first one clockwise
    m = ffmesh.from_triangulation(pts, tri, z_bottom=-1.0)
    a, b, c = (m.points[m.triangles[:, k]] for k in range(3))
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert np.all(area2 > 0)
    assert sorted(m.edge_labels.tolist()) == [1, 2, 3, 3]


# -- FreeFem eye --------------------------------------------------------------------------------
@needs_freefem
def test_freefem_eye_uniform_pressure_patch_test(surface, tmp_path):
    # docs/derivations.md D8.6: a uniform pressure on all of Gamma_out gives u = eps0 (r, z - z_b) exactly,
    # eps0 = -P (1 - 2 nu)/E; P2 reproduces it to rounding on any (polygonal) mesh. Rounding
    # is amplified by the condition number of the nu = 0.49 stiffness (~1e7): 1e-9 relative.
    m = ffmesh.dev_mesh(surface, tmp_path, size=0.03)
    E, nu, P = 0.2, 0.49, 1e-5
    sol = FreeFemEye(m, tmp_path, E, nu).solve([0.0, 1.2], [P, P], 1.2)
    eps0 = -P * (1 - 2 * nu) / E
    zb = surface.h(surface.R_eye)
    assert np.max(np.abs(sol.u_r - eps0 * sol.r)) < 1e-9 * abs(eps0)
    assert np.max(np.abs(sol.u_z - eps0 * (sol.z - zb))) < 1e-9 * abs(eps0)
    # |u| = |eps0| |x - (0, z_b)| is largest at the apex (the sclera is a circle about (0, z_b)).
    assert sol.u_max == pytest.approx(abs(eps0) * abs(zb), rel=1e-9)


@needs_freefem
def test_freefem_eye_missing_file_is_a_clear_error(surface, tmp_path):
    m = ffmesh.dev_mesh(surface, tmp_path, size=0.03)
    eye_ = FreeFemEye(m, tmp_path, 0.2, 0.49)
    eye_.mesh_file = tmp_path / "nope.msh"
    with pytest.raises(RuntimeError, match="FreeFem"):
        eye_.solve([0.0, 0.5], [1e-5, 1e-5], 0.5)


# -- the coupled peer -----------------------------------------------------------------------------
@needs_freefem
def test_coupled_peer_on_a_coarse_mesh_reproduces_notes(surface, tmp_path):
    m = ffmesh.dev_mesh(surface, tmp_path, size=0.02)
    L = Lens(surface, shapes.Posterior(lens("average")), shapes.Thickness(Thickness.constant(100)),
             0.1, SIGMA, np.linspace(0.0, 0.7, 351), rtol=1e-9, atol=1e-12)
    res = run(L, FreeFemEye(m, tmp_path, 0.2, 0.49), surface, eps=1e-5)
    assert res.converged and 3 <= res.iterations <= 6  # docs/derivations.md D16.3: 4 iterations at eps = 1e-6
    r, un = res.surface["r"], res.surface["u_n"]
    # docs/derivations.md D16.3 (C2): 0.540 um inward at r = 0, 0.2567 um outward in the limbus, printed to 3-4
    # digits; a 0.02 cm surface mesh is within 0.5 % of the converged values (mesh study).
    assert -un[0] * 1e4 == pytest.approx(0.540, rel=5e-3)
    assert un[(r > 0.4) & (r < 0.65)].max() * 1e4 == pytest.approx(0.2567, rel=5e-3)
    # docs/derivations.md D16.3: coupling moves Sigma from 1.0060005 (rigid, C2) down by O(2e-5).
    assert 1.00597 < res.lens.Sigma < 1.0060004
    assert np.allclose(normal_displacement(surface, r[:1], res.surface["u_r"][:1],
                                           res.surface["u_z"][:1]), un[:1])


@needs_freefem
def test_jump_factors_integrate_the_loaded_part_exactly(surface, tmp_path):
    m = ffmesh.dev_mesh(surface, tmp_path, size=0.03)
    eye_ = FreeFemEye(m, tmp_path, 0.2, 0.49)
    A, B = eye_._A, eye_._B
    k = int(np.argmin(np.abs(A[:, 0] - 0.7)))
    r_cut = A[k, 0] + 0.37 * (B[k, 0] - A[k, 0])
    jump = eye_.jump_factors(r_cut)
    t, w = np.polynomial.legendre.leggauss(5)
    t, w = (t + 1) / 2, w / 2
    c = np.array([q[2] for q in jump])
    # Interpolatory on 5 nodes: exact for degree <= 4, up to the rounding of a 5x5 Vandermonde.
    f = np.polynomial.Polynomial([0.3, -1.0, 2.0, 0.5, -4.0])
    assert np.sum(w * c * f(t)) == pytest.approx(f.integ()(0.37) - f.integ()(0.0), rel=1e-12)
    pts = np.array([q[:2] for q in jump])
    assert np.allclose(pts, A[k] + t[:, None] * (B[k] - A[k]), atol=1e-15)
    assert eye_.jump_factors(A[k, 0]) == []  # r_cut on a vertex: nothing to correct


@needs_freefem
def test_peer_and_eyelens_agree_on_a_coarse_mesh(tmp_path):
    import eyelens
    import peer_freefem as pf

    scene = pf.make_scene("fast", 0.02, stresses=False)
    el = eyelens.solve(scene)
    peer = pf.solve_peer(scene, pf.eyelens_mesh(scene), tmp_path)
    a = pf.agreement(peer, el)
    assert not a["interpolated"]  # compared at the shared mesh vertices
    # Same mesh, same model: they differ by straight-sided (FreeFem) vs curved (eyelens) P2
    # boundaries, a difference that falls as h^2 (measured 4e-4 at 0.02 cm, 1e-4 at 0.01 cm),
    # plus the coupling tolerance eps = 1e-5 of the fast preset on each side.
    assert a["un"] < 1e-3
    assert a["p"] < 1e-4
    assert abs(a["Sigma"]) < 1e-6  # Sigma moves by ~2e-5 from rigid to coupled (docs/derivations.md D16.3)
