"""The P2 mesh of the ocular domain: validity, exact boundary, area convergence, tags, bad input.

Coarse meshes (a few hundred vertices) keep the file fast; the invariants do not depend on size.
"""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from eyelens.errors import ParameterError
from eyelens.geometry import EYE_PRESETS, EyeShape, eye
from eyelens.mesh import Mesh
from eyelens.meshing import mesh_eye

COARSE = 0.02  # ~340 vertices for the average eye


@pytest.fixture(scope="module", params=list(EYE_PRESETS) + ["average_paper"])
def case(request):
    name = request.param
    e = eye("average", limbus="paper") if name == "average_paper" else eye(name)
    return e, mesh_eye(e, COARSE)


# -- an independent isoparametric P2 map -------------------------------------------------------------
# 7-point degree-5 rule on the reference triangle (Dunavant), and the corners.
_A, _B = 0.101286507323456, 0.470142064105115
QUAD_POINTS = np.array([[1 / 3, 1 / 3], [_A, _A], [1 - 2 * _A, _A], [_A, 1 - 2 * _A],
                        [_B, _B], [1 - 2 * _B, _B], [_B, 1 - 2 * _B], [0, 0], [1, 0], [0, 1]])


def jacobian_det(points, tri, xi, eta):
    """det of d(r, z)/d(xi, eta) for nodes v0 v1 v2 m01 m12 m20 at one reference point."""
    l0, l1, l2 = 1 - xi - eta, xi, eta
    # dN/dxi and dN/deta with N_vi = l_i (2 l_i - 1) and N_mij = 4 l_i l_j.
    dxi = np.array([-(4 * l0 - 1), 4 * l1 - 1, 0, 4 * (l0 - l1), 4 * l2, -4 * l2])
    deta = np.array([-(4 * l0 - 1), 0, 4 * l2 - 1, -4 * l1, 4 * l1, 4 * (l0 - l2)])
    X = points[tri]  # (M, 6, 2)
    a, b = X.transpose(0, 2, 1) @ dxi, X.transpose(0, 2, 1) @ deta
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def curved_area(m):
    # det J is a quadratic polynomial on a P2 element: the edge-midpoint rule integrates it exactly.
    return float(sum(jacobian_det(m.points, m.triangles, x, y).sum() / 6
                     for x, y in ((0.5, 0), (0.5, 0.5), (0, 0.5))))


def exact_area(e):
    """Integral of h(r) - h(R_eye) over [0, R_eye]; the sclera in its angle, where it is smooth."""
    h = lambda r: float(e.h(r)) - e.z_bottom  # noqa: E731
    tol = dict(epsabs=1e-14, epsrel=1e-13, limit=200)
    a = quad(h, 0.0, e.r_cornea, **tol)[0] + quad(h, e.r_cornea, e.r_sclera, **tol)[0]
    t0 = math.atan2(float(e.h(e.r_sclera)) - e.z_s, e.r_sclera)
    t1 = math.atan2(e.z_bottom - e.z_s, e.R_eye)
    sclera = lambda t: (e.z_s + e.R_s * math.sin(t) - e.z_bottom) * e.R_s * math.sin(t)  # noqa: E731
    return a + quad(sclera, t1, t0, **tol)[0]


def distance_to_surface(e, xy):
    """Distance from points that should lie on Gamma_out to it (vertical below r_sclera, radial on the sclera)."""
    r, z = xy[:, 0], xy[:, 1]
    sclera = r > e.r_sclera
    d = np.abs(z - e.h(np.clip(r, 0, e.R_eye)))
    d[sclera] = np.abs(np.hypot(r[sclera], z[sclera] - e.z_s) - e.R_s)
    return d


# -- validity ------------------------------------------------------------------------------------------
def test_triangles_positively_oriented_and_curved_jacobian_positive(case):
    e, m = case
    c = m.points[m.triangles[:, :3]]
    u, v = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
    signed = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    assert np.all(signed > 0)
    for x, y in QUAD_POINTS:
        assert np.all(jacobian_det(m.points, m.triangles, x, y) > 0)


def test_orientation_fix_flips_clockwise_p2_triangles():
    from eyelens.meshing.assemble import _orient

    # A curved clockwise triangle: v0 v2 v1 order of a CCW one, with its mids to match.
    pts = np.array([[0, 0], [1, 0], [0, 1], [0.5, -0.05], [0.5, 0.5], [0, 0.5]], dtype=float)
    cw = np.array([[0, 2, 1, 5, 4, 3]])
    fixed = _orient(pts, cw.copy())
    assert fixed.tolist() == [[0, 1, 2, 3, 4, 5]]
    assert all(jacobian_det(pts, fixed, x, y)[0] > 0 for x, y in QUAD_POINTS)


def test_no_orphans_and_corners_first(case):
    _, m = case
    assert np.array_equal(np.unique(m.triangles), np.arange(m.n_nodes))
    assert np.array_equal(np.unique(m.triangles[:, :3]), np.arange(m.n_vertices))
    assert m.triangles.shape == (m.n_triangles, 6) and m.points.shape == (m.n_nodes, 2)
    # Euler for a disc triangulated by P2: nodes = vertices + edges, edges = V + T - 1.
    assert m.n_nodes == m.n_vertices + (m.n_vertices + m.n_triangles - 1)


def test_surface_nodes_lie_on_gamma_out(case):
    e, m = case
    ed = m.surface_edges
    # Corners and mids are projected onto h in double precision.
    assert np.max(distance_to_surface(e, m.points[ed[:, :2].ravel()])) < 1e-12
    assert np.max(distance_to_surface(e, m.points[ed[:, 2]])) < 1e-12
    # Mids sit near the middle of their arc, so the curved map is close to affine along it.
    p0, p1, pm = (m.points[ed[:, k]] for k in range(3))
    ratio = np.linalg.norm(pm - p0, axis=1) / np.linalg.norm(p1 - pm, axis=1)
    assert np.all(np.abs(ratio - 1) < 0.02)


def test_surface_edges_form_ordered_chain(case):
    e, m = case
    ed, p = m.surface_edges, m.points
    assert np.all(p[ed[:, 0], 0] < p[ed[:, 1], 0])
    assert np.array_equal(ed[1:, 0], ed[:-1, 1])
    assert p[ed[0, 0]].tolist() == [0.0, float(e.h(0.0))]
    assert p[ed[-1, 1]].tolist() == [e.R_eye, e.z_bottom]
    # Vertices at the limbus bounds and at the lens-zone edge (h'' may jump there).
    corners_r = p[ed[:, 0], 0]
    for r in (e.r_cornea, e.r_sclera, m.meta["lens_zone"]):
        assert np.any(corners_r == r)


def test_boundary_tags(case):
    e, m = case
    ax, bo = m.axis_nodes, m.bottom_nodes
    assert np.all(m.points[ax, 0] == 0.0) and np.all(m.points[bo, 1] == e.z_bottom)
    assert len(ax) % 2 == 1 and len(bo) % 2 == 1  # corners and mids alternate along a segment
    assert m.points[ax[0]].tolist() == [0.0, e.z_bottom] and m.points[ax[-1]].tolist() == [0.0, float(e.h(0))]
    assert m.points[bo[-1]].tolist() == [e.R_eye, e.z_bottom]
    # No other node lies on these lines.
    others = np.setdiff1d(np.arange(m.n_nodes), np.concatenate([ax, bo]))
    assert np.all(m.points[others, 0] > 0) and np.all(m.points[others, 1] > e.z_bottom)


def test_sizes_on_gamma_out():
    e = eye("average")
    m = mesh_eye(e, 0.01)
    ed, p = m.surface_edges, m.points
    length = np.linalg.norm(p[ed[:, 1]] - p[ed[:, 0]], axis=1)
    r = p[ed[:, 0], 0]
    lens = length[p[ed[:, 1], 0] <= 0.8]
    # gmsh rounds the number of edges per curve and its distance samples add <= (growth-1)/4.
    assert 0.85 * 0.01 < np.median(lens) < 1.15 * 0.01 and lens.max() < 1.3 * 0.01
    assert length[r > 1.15].max() == pytest.approx(m.meta["surface_size"], rel=0.3)


# -- area: curved P2 boundary converges at fourth order ------------------------------------------------
def test_area_converges_at_fourth_order():
    e = eye("flat_cornea", limbus="paper")  # the largest curvatures and h'' jumps
    A = exact_area(e)
    hs, errs = [], []
    for s in (0.05, 0.035, 0.025, 0.0175, 0.0125):
        m = mesh_eye(e, s, surface_size=s, interior_size=4 * s)
        ed = m.surface_edges
        hs.append(np.max(np.linalg.norm(m.points[ed[:, 1]] - m.points[ed[:, 0]], axis=1)))
        errs.append(abs(curved_area(m) - A))
        assert curved_area(m) == pytest.approx(m.area(), rel=1e-13)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # Quadratic interpolation of the boundary through its arc midpoints loses O(h^5) area per
    # edge (Simpson-like cancellation), so O(h^4) overall; the spread of a few 0.1 comes from
    # the unstructured edge lengths.
    assert 3.5 < order < 4.6, (order, errs)
    assert errs[-1] < 1e-8


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_area_matches_domain(name):
    e = eye(name)
    m = mesh_eye(e, 0.01)
    # At 0.01 cm the O(h^4) boundary error is ~1e-10 (test above); 1e-8 leaves room for all shapes.
    assert m.area() == pytest.approx(exact_area(e), abs=1e-8)


# -- resolution, determinism ------------------------------------------------------------------------------
def test_vertex_count_grows_as_size_shrinks():
    e = eye("average")
    counts = [mesh_eye(e, s).n_vertices for s in (0.05, 0.03, 0.02, 0.01, 0.006, 0.004)]
    assert all(a < b for a, b in zip(counts, counts[1:])), counts
    # The paper's study spans 344-7697 vertices; the coarse end of the range is reachable here.
    assert counts[2] < 400 < counts[3]


def test_max_edge_length_shrinks_with_size():
    e = eye("average")
    lengths = [mesh_eye(e, s).max_edge_length for s in (0.008, 0.004, 0.002)]
    assert lengths[0] > lengths[1] > lengths[2]


def test_deterministic():
    e = eye("flat_sclera")
    a, b = mesh_eye(e, 0.01), mesh_eye(e, 0.01)
    for k in ("points", "triangles", "surface_edges", "axis_nodes", "bottom_nodes"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


def test_works_when_gmsh_is_already_initialized():
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.model.add("user_model")
        m = mesh_eye(eye("average"), COARSE)
        assert gmsh.isInitialized() and "user_model" in gmsh.model.list()
    finally:
        gmsh.finalize()
    assert m.n_vertices > 0


def test_breakpoints_get_vertices():
    e = eye("average")
    m = mesh_eye(e, COARSE, breakpoints=(0.7213, 0.333))
    r = m.points[m.surface_edges[:, 0], 0]
    assert np.any(r == 0.7213) and np.any(r == 0.333)


# -- I/O --------------------------------------------------------------------------------------------------
def test_save_load_roundtrip(tmp_path, case):
    _, m = case
    m.save(tmp_path / "m.npz")
    n = Mesh.load(tmp_path / "m.npz")
    for k in ("points", "triangles", "surface_edges", "axis_nodes", "bottom_nodes"):
        assert np.array_equal(getattr(m, k), getattr(n, k))
    assert n.n_vertices == m.n_vertices and n.meta == m.meta


def test_vtu_export(tmp_path):
    import meshio

    m = mesh_eye(eye("average"), COARSE)
    path = tmp_path / "m.vtu"
    m.to_meshio().write(path)
    back = meshio.read(path)
    assert back.cells[0].type == "triangle6"
    assert np.array_equal(back.cells[0].data, m.triangles)
    assert np.allclose(back.points[:, :2], m.points, rtol=0, atol=0)


def test_load_rejects_foreign_file(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(ParameterError, match="missing array"):
        Mesh.load(tmp_path / "x.npz")


# -- bad input --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, key", [
    (dict(size=0.0), "mesh.size"),
    (dict(size=-0.01), "mesh.size"),
    (dict(size=float("nan")), "mesh.size"),
    (dict(size="fine"), "mesh.size"),
    (dict(size=0.5), "mesh.size"),
    (dict(size=2e-5), "mesh.size"),                      # ~1e7 vertices: refused before meshing
    (dict(size=1e-4, interior_size=1e-4, surface_size=1e-4), "mesh.size"),
    (dict(size=0.01, surface_size=0.005), "mesh.surface_size"),
    (dict(size=0.01, interior_size=0.005), "mesh.interior_size"),
    (dict(size=0.01, surface_size=0.05, interior_size=0.02), "mesh.interior_size"),
    (dict(growth=1.0), "mesh.growth"),
    (dict(growth=float("inf")), "mesh.growth"),
    (dict(lens_zone=0.0), "mesh.lens_zone"),
    (dict(lens_zone=25.0), "mesh.lens_zone"),
    (dict(breakpoints=(1.2,)), "mesh.breakpoints"),
])
def test_bad_parameters_name_the_key(kwargs, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        mesh_eye(eye("average"), **kwargs)


def test_interior_size_below_default_surface_size_caps_it():
    m = mesh_eye(eye("average"), 0.01, interior_size=0.02)
    assert m.meta["surface_size"] == 0.02 and m.meta["interior_size"] == 0.02


def test_vertex_limit_message_is_actionable(monkeypatch):
    # Every size the scene keys allow (mesh.size >= 2e-4) stays below the 2e6 limit on the
    # average eye (the memory check refuses the finest first), so lower the limit to reach it.
    import eyelens.meshing.sizes

    monkeypatch.setattr(eyelens.meshing.sizes, "MAX_VERTICES", 1000)
    with pytest.raises(ParameterError, match=r"more than the limit 1e\+03"):
        mesh_eye(eye("average"), 0.004)
    with pytest.raises(ParameterError, match=r"mesh.size = 2e-05: allowed range is \[0.0002, 0.2\]"):
        mesh_eye(eye("average"), 2e-5)  # the scene key's range


def test_too_coarse_for_a_sharply_curved_surface():
    # Found by a random sweep: a strongly oblate cornea on a narrow domain at size 0.2 cm.
    e = EyeShape(K_c=0.6818030412385483, e2=0.7954568973280204, R_s=3.7433711512003116,
                 r_cornea=0.16461321765308737, r_sclera=0.38227220671140627, R_eye=0.528261786962453,
                 sag_chord=0.407404965853043, sag=0.3472475522819752)
    with pytest.raises(ParameterError, match=r"mesh\.size = 0\.2: .* inverted"):
        mesh_eye(e, 0.2)
    assert mesh_eye(e, 0.05).n_vertices > 0


def test_rejects_non_eye():
    with pytest.raises(ParameterError, match="EyeShape"):
        mesh_eye("average", 0.01)


# -- figure -------------------------------------------------------------------------------------------------
def test_mesh_figure_writes_png(tmp_path, case):
    from eyelens.plots.geometry import mesh_figure

    _, m = case
    path = mesh_figure(m, tmp_path / "mesh.png")
    assert path.stat().st_size > 10_000 and path.read_bytes()[:4] == b"\x89PNG"


def test_meshing_keeps_pythons_sigpipe_handling():
    # gmsh.initialize resets SIGPIPE to SIG_DFL in C (Python's signal.getsignal does not see it);
    # a process that meshed then died on a write to a closed pipe (seen as exit 141 of the test
    # suite) instead of getting BrokenPipeError. Checked in a child process, by the real write.
    import subprocess
    import sys

    script = ("import os\nfrom eyelens.geometry import eye\nfrom eyelens.meshing import mesh_eye\n"
              "mesh_eye(eye('average'), size=0.02)\nr, w = os.pipe()\nos.close(r)\n"
              "try:\n    os.write(w, b'x')\nexcept BrokenPipeError:\n    print('raised')\n")
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "raised", (p.returncode, p.stderr)
