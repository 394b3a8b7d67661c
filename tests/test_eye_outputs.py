"""Eye outputs and robustness: pressure jumps, the axis, point evaluation, bad input."""
import numpy as np
import pytest

from _meshes import eye_mesh
from eyelens import geometry
from eyelens.errors import ParameterError
from eyelens.eye import Eye

R_EDGE = 0.7213  # eye reference radius of the lens edge, average lens on the average eye (docs/derivations.md D9)


@pytest.fixture(scope="module")
def shape():
    return geometry.eye("average")


@pytest.fixture(scope="module")
def mesh(shape):
    return eye_mesh(shape, size=0.02)


def suction(r):
    """A suction-like profile: positive at the centre and edge, negative in the limbus (MPa)."""
    return 3.05e-5 - 2.2e-4 * r**2 + 2.9e-4 * r**4


def test_vertical_resultant_of_a_jump_inside_an_edge_is_exact(shape, mesh):
    """n_z ds = dr on any parametrized curve, so sum_k f_z,k = -int_0^r_cut P r dr exactly."""
    eye = Eye(mesh, nu=0.49, E=0.2)
    pts = mesh.points
    # Put the cut at t = 0.37 of the surface edge around r = 0.72: strictly inside an edge.
    k = int(np.argmin(np.abs(pts[mesh.surface_edges[:, 2], 0] - 0.72)))
    a, b, m = mesh.surface_edges[k]
    t = 0.37
    r_cut = (1 - t) * (1 - 2 * t) * pts[a, 0] + t * (2 * t - 1) * pts[b, 0] + 4 * t * (1 - t) * pts[m, 0]
    assert min(abs(pts[mesh.surface_edges].reshape(-1, 2)[:, 0] - r_cut)) > 1e-3
    r_s = np.linspace(0, 0.75, 173)           # samples fall inside edges too
    P_s = suction(r_s)
    f = eye.load(r_s, P_s, r_cut)
    # Exact integral of the piecewise-linear interpolant times r on [0, r_cut].
    exact = 0.0
    for i in range(len(r_s) - 1):
        lo, hi = r_s[i], min(r_s[i + 1], r_cut)
        if hi <= lo:
            break
        s = (P_s[i + 1] - P_s[i]) / (r_s[i + 1] - r_s[i])
        c0 = P_s[i] - s * r_s[i]                 # P = c0 + s r on this piece
        exact += c0 * (hi**2 - lo**2) / 2 + s * (hi**3 - lo**3) / 3
    # Gauss on every piece is exact for the degree-7 integrand: round-off of ~1000 terms.
    assert abs(f[1::2].sum() + exact) <= 1e-13 * np.abs(P_s).max() * r_cut**2
    # The load vanishes on nodes that touch only edges beyond the cut.
    beyond = np.setdiff1d(mesh.surface_edges[k + 1:], mesh.surface_edges[k])
    assert beyond.size > 10 and np.all(f[2 * beyond] == 0) and np.all(f[2 * beyond + 1] == 0)
    assert np.any(f[2 * mesh.surface_edges[k]] != 0)


def test_no_nan_near_the_axis_and_hoop_limit(shape, mesh):
    eye = Eye(mesh, nu=0.49, E=0.2)
    r_s = np.linspace(0, R_EDGE, 400)
    u = eye.solve(eye.load(r_s, suction(r_s), R_EDGE))
    assert np.all(np.isfinite(u))
    assert np.all(u[mesh.axis_nodes, 0] == 0) and np.all(u[mesh.bottom_nodes, 1] == 0)
    S, S_eff = eye.stresses(u)
    assert np.all(np.isfinite(S)) and np.all(np.isfinite(S_eff))
    # Directly from the gradient on the axis: u_r/r -> du_r/dr, hence S_tt = S_rr exactly.
    from eyelens import _core
    axis_pts = np.c_[np.zeros(5), np.linspace(shape.z_bottom, 0, 5)]
    Sa = _core.stress_at_points(eye.solver, u, axis_pts)
    assert np.all(np.isfinite(Sa))
    assert np.abs(Sa[:, 2] - Sa[:, 0]).max() <= 1e-12 * np.abs(Sa).max()
    # The projected nodal field obeys the same symmetry on the axis up to discretisation
    # error; S_tt - S_rr there is far below the stress scale (a missing limit would blow up).
    ax = np.asarray(mesh.axis_nodes)
    assert np.abs(S[ax, 2] - S[ax, 0]).max() < 0.05 * np.abs(S).max()
    st = eye.strip(u, shape, depths=np.linspace(0, 0.05, 6), r=np.array([0.0, 1e-9, 0.3, 0.72, 1.19]))
    for key in ("S_tn", "S_tt", "S_eff", "S_eff_avg"):
        assert np.all(np.isfinite(st[key])), key
    # Traction-free shear on Gamma_out (S n = -P n, docs/derivations.md D14): t.S.n at d = 0 is a small
    # discretisation residue compared with the hoop-plane stress t.S.t.
    assert np.abs(st["S_tn"][:, 0]).max() < 0.1 * np.abs(st["S_tt"]).max()


def test_surface_profile_sorted_and_normal_component(shape, mesh):
    eye = Eye(mesh, nu=0.49, E=0.2)
    r_s = np.linspace(0, R_EDGE, 100)
    u = eye.solve(eye.load(r_s, suction(r_s), R_EDGE))
    p = eye.surface_profile(u, shape)
    assert np.all(np.diff(p["r"]) > 0)
    assert p["r"][0] == 0 and abs(p["r"][-1] - shape.R_eye) < 1e-12
    nr, nz = shape.normal(p["r"])
    assert np.allclose(p["u_n"], p["u_r"] * nr + p["u_z"] * nz, rtol=0, atol=1e-18)
    assert np.allclose(p["norm"], np.hypot(p["u_r"], p["u_z"]))
    # Positive pressure at the apex pushes it in (u_n < 0), the limbus suction pulls it out.
    assert p["u_n"][0] < 0 and p["u_n"][np.argmin(abs(p["r"] - 0.55))] > 0


def test_homogeneous_modulus_rescales_without_refactorizing(mesh):
    eye = Eye(mesh, nu=0.49, E=0.2)
    f = eye.load([0.0, 0.5], [1e-5, -1e-5], 0.6)
    u1 = eye.solve(f)
    t_factor = eye.timings["factorization"]
    eye.set_modulus(0.4)
    u2 = eye.solve(f)
    assert eye.timings["factorization"] == t_factor  # no new factorization happened
    assert np.abs(u1 - 2 * u2).max() <= 1e-15 * np.abs(u1).max()


def test_modulus_field_callable(shape, mesh):
    f_E = lambda r, z: np.where(r < 0.5, 0.2, 1.0)  # noqa: E731
    eye = Eye(mesh, nu=0.49, E=f_E)
    assert callable(eye.E)
    f = eye.load([0.0], [1e-5], 0.7)
    u_field = eye.solve(f)
    eye.set_modulus(0.2)
    u_soft = eye.solve(f)
    # Stiffer sclera: less displacement overall, and it is a different solution.
    assert np.all(np.isfinite(u_field))
    assert np.abs(u_field).max() < np.abs(u_soft).max()
    eye.set_modulus(lambda r, z: 0.2)             # a scalar-valued callable broadcasts
    assert np.abs(eye.solve(f) - u_soft).max() <= 1e-10 * np.abs(u_soft).max()


def test_point_evaluation_inside_and_outside(shape, mesh):
    eye = Eye(mesh, nu=0.49, E=0.2)
    q = eye.quadrature_points[::7]
    # r and z are in the isoparametric space: reproduced exactly at interior points.
    assert np.abs(eye.evaluate(mesh.points, q) - q).max() < 1e-13
    outside = np.array([[0.3, 0.05], [1.3, -0.5], [0.5, shape.z_bottom - 0.1], [-0.1, -0.3]])
    assert np.isnan(eye.evaluate(mesh.points, outside)).all()


@pytest.mark.parametrize("kwargs, match", [
    (dict(nu=0.5), "eye.nu"), (dict(nu=-0.1), "eye.nu"), (dict(nu="0.3"), "eye.nu"),
    (dict(E=0.0), "eye.E"), (dict(E=np.nan), "eye.E"), (dict(E=-1.0), "eye.E"),
    (dict(E=lambda r, z: -r), "eye.E"), (dict(E=lambda r, z: np.ones(3)), "eye.E"),
    (dict(quadrature_degree=3), "quadrature_degree"), (dict(quadrature_degree=6.0), "quadrature_degree"),
])
def test_bad_parameters(mesh, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Eye(mesh, **kwargs)


def test_bad_meshes(mesh):
    from types import SimpleNamespace
    good = dict(points=mesh.points, triangles=mesh.triangles, surface_edges=mesh.surface_edges,
                axis_nodes=mesh.axis_nodes, bottom_nodes=mesh.bottom_nodes)
    with pytest.raises(ParameterError, match="bottom_nodes"):
        Eye(SimpleNamespace(**{k: v for k, v in good.items() if k != "bottom_nodes"}))
    with pytest.raises(ParameterError, match="mesh.points"):
        Eye(SimpleNamespace(**{**good, "points": mesh.points[:, :1]}))
    with pytest.raises(ParameterError, match="mesh.triangles"):
        Eye(SimpleNamespace(**{**good, "triangles": mesh.triangles[:, :3]}))
    bad = mesh.triangles.copy()
    bad[0, 0] = len(mesh.points)
    with pytest.raises(ParameterError, match="mesh.triangles"):
        Eye(SimpleNamespace(**{**good, "triangles": bad}))
    flipped = mesh.triangles.copy()
    flipped[0] = flipped[0][[0, 2, 1, 5, 4, 3]]
    with pytest.raises(ParameterError, match="clockwise"):
        Eye(SimpleNamespace(**{**good, "triangles": flipped}))
    with pytest.raises(ParameterError, match="boundary edge"):
        Eye(SimpleNamespace(**{**good, "surface_edges": mesh.triangles[:2, [0, 1, 3]]}))


def test_bad_calls(shape, mesh):
    eye = Eye(mesh, nu=0.49, E=0.2)
    n = len(mesh.points)
    with pytest.raises(ParameterError, match="increasing"):
        eye.load([0.0, 0.0], [1.0, 1.0], 0.5)
    with pytest.raises(ParameterError, match="equal length"):
        eye.load([0.0, 0.1], [1.0], 0.5)
    with pytest.raises(ParameterError, match="finite"):
        eye.load([0.0, 0.1], [1.0, np.nan], 0.5)
    with pytest.raises(ParameterError, match="r_cut"):
        eye.load([0.0], [1.0], np.nan)
    with pytest.raises(ParameterError, match="load"):
        eye.solve(np.zeros(n))
    with pytest.raises(ParameterError, match="load"):
        eye.solve(np.full(2 * n, np.nan))
    u = np.zeros((n, 2))
    with pytest.raises(ParameterError, match="u"):
        eye.surface_profile(np.zeros((n, 3)), shape)
    with pytest.raises(ParameterError, match="strip.depths"):
        eye.strip(u, shape, depths=[0.1], r=[0.2])
    with pytest.raises(ParameterError, match="strip.r"):
        eye.strip(u, shape, depths=[0.0], r=[1.5])
    with pytest.raises(ParameterError, match="average_depth"):
        eye.strip(u, shape, depths=[0.0], r=[0.2], average_depth=0.0)
    with pytest.raises(ParameterError, match="tol"):
        eye.evaluate(mesh.points, [[0.1, -0.1]], tol=0.5)


def test_strip_average_rule_is_numpys_gauss_legendre_bit_for_bit():
    # The strip average's 4-point rule is written out to keep numpy.polynomial off the cold path;
    # it must stay exactly the rule it replaced (rel_S_eff would move in the last bits otherwise).
    from eyelens import eye as eye_module
    x, w = np.polynomial.legendre.leggauss(4)
    assert np.array_equal(eye_module._GAUSS4_X, x) and np.array_equal(eye_module._GAUSS4_W, w)
