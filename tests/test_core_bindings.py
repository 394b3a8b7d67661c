"""What the bindings of eyelens._core promise beyond conversions: SolverFailure carries the C++
failure's kind, CouplingOptions takes its defaults and its relaxation names from the C++ core,
and the P2 element maps the mesh checks with are the core's.
"""
import numpy as np
import pytest

import eyelens
from eyelens import _core, geometry, pipeline
from eyelens.errors import ParameterError
from eyelens.meshing import mesh_eye
from eyelens.scene import Scene

FAST = {"output.strip": False, "output.stresses": False, "output.fields": False}
GRID = list(np.linspace(0.0, 0.7, 701))


# -- SolverFailure.kind ---------------------------------------------------------------------------
def _lens_failure(lens_shape, eye_shape, **opts):
    opt = _core.LensOptions(**opts)
    with pytest.raises(_core.SolverFailure) as info:
        _core.solve_lens(eye_shape.core, None, lens_shape.core, geometry.Thickness.constant(100.0).core,
                         0.1, 0.49, list(np.linspace(0.0, lens_shape.R_lens, 701)), opt)
    return info.value


def test_solver_failure_is_a_runtime_error_with_a_kind():
    assert issubclass(_core.SolverFailure, RuntimeError)
    assert _core.SolverFailure("made in Python").kind == ""


def test_lens_failures_carry_their_kind():
    steep = geometry.LensShape(K=0.5, z_lens=-0.9, R_lens=0.7)  # conforms at Sigma = 0.932
    e = _lens_failure(steep, geometry.eye("average"), max_bracket_expansions=0)
    assert e.kind == "no_root" and str(e).startswith("no_root: ")
    wide = geometry.LensShape(K=0.87, z_lens=-0.8, R_lens=1.1)  # beyond the flat sclera's R_eye
    e = _lens_failure(wide, geometry.eye("flat_sclera"))
    assert e.kind == "surface_domain" and str(e).startswith("surface_domain: ")


@pytest.mark.parametrize("size", [0.1, 0.2])  # nodes farther apart than the knots; too few nodes
def test_a_mesh_failure_of_the_coupling_is_a_parameter_error(size, monkeypatch):
    kinds = []
    real = _core.solve_coupled

    def spy(*args):
        try:
            return real(*args)
        except _core.SolverFailure as e:
            kinds.append(e.kind)
            raise

    monkeypatch.setattr(pipeline._core, "solve_coupled", spy)
    with pytest.raises(ParameterError, match=rf"mesh\.size = {size} with solver\.knot_spacing = 0\.04: mesh: "):
        eyelens.solve(Scene({}, **FAST, **{"mesh.size": size, "lens.E": 0.5}))
    assert kinds == ["mesh"]


# -- CouplingOptions ------------------------------------------------------------------------------
def test_coupling_options_relaxation_names():
    for name in ("none", "fixed", "aitken", "anderson"):
        assert _core.CouplingOptions(relaxation=name).relaxation == name
    o = _core.CouplingOptions()
    o.relaxation = "aitken"
    assert o.relaxation == "aitken"
    with pytest.raises(ValueError, match=r"solver\.relaxation = 'newton': expected one of none, fixed, aitken, anderson"):
        _core.CouplingOptions(relaxation="newton")
    with pytest.raises(ValueError, match=r"solver\.relaxation"):
        o.relaxation = "Anderson"
    assert o.relaxation == "aitken"


def test_coupling_options_defaults_are_the_documented_ones():
    o = _core.CouplingOptions()
    assert (o.eps, o.max_iterations, o.relaxation, o.omega, o.knot_spacing, o.spline_x_max) == \
        (1e-6, 100, "none", 1.0, 0.04, 0.95)
    assert (o.divergence_factor, o.anderson_depth, o.max_step_halvings, o.trust_fraction) == (1e3, 20, 12, 0.25)
    assert (o.tighten_after, o.min_lens_rtol, o.stall_iterations) == (10, 1e-13, 25)


@pytest.mark.parametrize("method", ["fixed", "aitken", "none"])
def test_omega_above_one_is_accepted_where_it_means_over_relaxation(method):
    r = eyelens.solve(Scene({}, **FAST, **{"accuracy": "fast", "solver.relaxation": method, "solver.omega": 1.5}))
    assert r.converged, r["stop_reason"]


# -- P2 element maps -----------------------------------------------------------------------------
def _det_reference(points, tri, xi):
    """det J of the 6-node map, written out independently of cpp/p2_element.hpp."""
    x, y = xi[:, 0], xi[:, 1]
    l0 = 1.0 - x - y
    # Nodes v0 v1 v2 m01 m12 m20; N_vi = l_i (2 l_i - 1), N_mij = 4 l_i l_j.
    dx = np.stack([1 - 4 * l0, 4 * x - 1, 0 * x, 4 * (l0 - x), 4 * y, -4 * y], axis=1)
    dy = np.stack([1 - 4 * l0, 0 * x, 4 * y - 1, -4 * x, 4 * x, 4 * (l0 - y)], axis=1)
    X = points[tri]                                   # (M, 6, 2)
    a, b = np.einsum("mnc,qn->mqc", X, dx), np.einsum("mnc,qn->mqc", X, dy)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def test_jacobian_determinants_are_the_p2_map():
    m = mesh_eye(geometry.eye("average"), 0.02)
    xi = np.array([[1 / 3, 1 / 3], [0.1, 0.7], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    det = _core.p2_jacobian_determinants(m.points, m.triangles, xi)
    assert det.shape == (m.n_triangles, len(xi)) and det.flags.c_contiguous
    ref = _det_reference(m.points, m.triangles, xi)
    assert np.max(np.abs(det - ref)) <= 1e-14 * np.max(np.abs(ref))
    assert np.array_equal(m.jacobian(xi), det)


def test_jacobian_determinants_refuse_bad_input():
    pts = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0], [0.5, 0.5], [0, 0.5]], dtype=float)
    tri = np.arange(6)[None, :]
    assert _core.p2_jacobian_determinants(pts, tri, [[0.2, 0.2]])[0, 0] == pytest.approx(1.0)
    with pytest.raises(ValueError, match=r"mesh\.triangles\[0\]: node index 6 not in \[0, 6\)"):
        _core.p2_jacobian_determinants(pts, tri + 1, [[0.2, 0.2]])
    with pytest.raises(ValueError, match=r"xi: expected an \(n, 2\) float array of \(xi, eta\)"):
        _core.p2_jacobian_determinants(pts, tri, [0.2, 0.2])
    with pytest.raises(ValueError, match=r"triangles: expected an \(n, 6\) integer array"):
        _core.p2_jacobian_determinants(pts, tri[:, :3], [[0.2, 0.2]])
