"""Accuracy presets and the speed/accuracy knobs: resolution, validation, geometry.

The presets' errors and times are measured in bench/speed_accuracy.py, never asserted here.
"""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from eyelens import pipeline, post
from eyelens.errors import ParameterError
from eyelens.geometry import eye
from eyelens.meshing import mesh_eye
from eyelens.scene import ACCURACY, KEYS_BY_NAME, PRESETS, Scene

# Keys where a larger value is coarser (cheaper, less accurate).
COARSER_IS_LARGER = ("mesh.size", "solver.eps", "solver.rtol", "solver.atol", "solver.lens_grid_step")


@pytest.mark.parametrize("accuracy", ACCURACY)
def test_each_preset_resolves_to_its_values(accuracy):
    s = Scene({"accuracy": accuracy})
    for key, value in PRESETS[accuracy].items():
        assert s[key] == value, key
        assert KEYS_BY_NAME[key].default is None  # only unset keys take preset values
    assert s.to_dict()["mesh"]["size"] == PRESETS[accuracy]["mesh.size"]  # what the run records


def test_balanced_is_the_default_and_the_papers_resolution():
    assert Scene()["accuracy"] == "balanced"
    assert Scene()["solver.eps"] == 1e-6  # the paper's coupling tolerance
    assert Scene()["solver.lens_grid_step"] == 0.001  # the paper's lens grid


def test_explicit_keys_override_the_preset():
    s = Scene({"accuracy": "fast", "mesh": {"size": 0.01}, "solver": {"eps": 1e-7}})
    assert s["mesh.size"] == 0.01 and s["solver.eps"] == 1e-7
    assert s["solver.rtol"] == PRESETS["fast"]["solver.rtol"]


@pytest.mark.parametrize("coarse, fine", [("fast", "balanced"), ("balanced", "accurate")])
def test_presets_are_ordered_in_every_tolerance(coarse, fine):
    for key in COARSER_IS_LARGER:
        assert PRESETS[coarse][key] > PRESETS[fine][key], key
    # Never a coarser rule or a coarser strip in the finer preset.
    for key in ("output.strip_step",):
        assert PRESETS[coarse][key] >= PRESETS[fine][key], key
    assert PRESETS[coarse]["mesh.quadrature_degree"] <= PRESETS[fine]["mesh.quadrature_degree"]


@pytest.fixture(scope="module")
def meshes():
    pipeline.clear_caches()
    return {a: pipeline._mesh(*pipeline.mesh_key(Scene({"accuracy": a}))) for a in ("fast", "balanced")}


def test_fast_mesh_has_fewer_vertices(meshes):
    # The paper's mesh had 2,806 vertices; balanced is meant to match it (gmsh's count is not
    # exactly predictable: within 5 %).
    assert meshes["balanced"].n_vertices == pytest.approx(2806, rel=0.05)
    assert meshes["fast"].n_vertices < meshes["balanced"].n_vertices / 5


# -- knobs: validation ---------------------------------------------------------------------------
@pytest.mark.parametrize("key, value", [
    ("mesh.quadrature_degree", 7), ("mesh.quadrature_degree", 6.0), ("mesh.quadrature_degree", True),
    ("mesh.curved", "yes"), ("mesh.curved", 1), ("mesh.growth", 1.0), ("mesh.growth", 3.0),
    ("mesh.surface_size", 0.0), ("output.strip_step", 0.0), ("output.strip_step", 0.5),
    ("output.strip_step", "fine"),
])
def test_bad_knob_values_name_the_key(key, value):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        Scene({key: value})


def test_surface_size_below_size_is_refused_by_the_mesher():
    s = Scene({"mesh.size": 0.01, "mesh.surface_size": 0.005})
    with pytest.raises(ParameterError, match=r"mesh\.surface_size"):
        pipeline._mesh(*pipeline.mesh_key(s))


# -- knobs: what they do ----------------------------------------------------------------------------
def _mid_offsets(m):
    P, T = m.points, m.triangles
    return np.concatenate([np.linalg.norm(P[T[:, c]] - 0.5 * (P[T[:, a]] + P[T[:, b]]), axis=1)
                           for a, b, c in ((0, 1, 3), (1, 2, 4), (2, 0, 5))])


def _exact_area(e):
    """Area of Omega: int_0^R_eye (h(r) - h(R_eye)) dr, piecewise to respect the limbus bounds."""
    cuts = [0.0, e.r_cornea, e.r_sclera, e.R_eye]
    f = lambda r: float(e.h(r)) - e.z_bottom
    return sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0] for a, b in zip(cuts[:-1], cuts[1:]))


def _polygon_area(m, e):
    """Area enclosed by the axis, the bottom and the chords through the surface vertices."""
    ed = m.surface_edges
    surf = m.points[np.append(ed[:, 0], ed[-1, 1])]        # apex ... rim, increasing r
    ring = np.vstack([[0.0, e.z_bottom], surf[::-1]])        # counter-clockwise, rim on the bottom
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_straight_sided_mesh_has_affine_elements_with_vertices_on_h():
    e = eye("average")
    straight, curved = mesh_eye(e, 0.02, curved=False), mesh_eye(e, 0.02)
    assert np.array_equal(straight.triangles, curved.triangles)  # same mesh, only the mids differ
    assert np.all(_mid_offsets(straight) == 0.0)
    assert _mid_offsets(curved).max() > 1e-5  # the curved one bends its surface edges
    v = straight.surface_edges[:, :2].ravel()
    graph = straight.points[v, 0] < e.r_sclera      # where Gamma_out is snapped vertically onto h
    # 1e-15 cm: round-off of h at |z| ~ 0.4 cm.
    assert np.abs(straight.points[v, 1] - e.h(straight.points[v, 0]))[graph].max() < 1e-15
    assert straight.meta["curved"] is False and curved.meta["curved"] is True
    # Area: the straight mesh is the inscribed polygon (chord error ~ size^2 kappa / 12 per unit
    # length, ~1e-4 cm^2 here), the curved one is exact to O(h^4) (~1e-8 at this size).
    A = _exact_area(e)
    assert straight.area() == pytest.approx(_polygon_area(straight, e), rel=1e-12)
    assert abs(curved.area() - A) < 1e-3 * abs(straight.area() - A)


def test_straight_sided_and_curved_eyes_agree_to_the_discretisation_error():
    # bench/speed_accuracy.py: at the fast resolution both are ~3e-3 (u_n, L-inf relative) from
    # the converged reference, so they differ by at most ~1e-2.
    pipeline.clear_caches()
    import eyelens

    a = eyelens.solve({"accuracy": "fast", "output": {"strip": False}})
    b = eyelens.solve({"accuracy": "fast", "mesh": {"curved": False}, "output": {"strip": False}})
    assert a["n_vertices"] == b["n_vertices"]
    scale = np.abs(a.surface["u_n"]).max()
    assert 0 < np.abs(a.surface["u_n"] - b.surface["u_n"]).max() < 1e-2 * scale


def test_strip_radii_cover_the_range_and_end_at_r_max():
    r = post.strip_radii(0.0025, 1.2)
    assert r[0] == 0.0 and r[-1] == 1.0 and r.size == 401
    r = post.strip_radii(0.003, 0.9)  # an eye smaller than 1 cm: up to R_eye
    assert r[-1] == 0.9 and math.isclose(np.diff(r).max(), 0.9 / 300)
