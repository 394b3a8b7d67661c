"""What the bindings of eyelens._core promise beyond conversions: SolverFailure carries the C++
failure's kind, and CouplingOptions takes its defaults and its relaxation names from the C++ core.
"""
import numpy as np
import pytest

import eyelens
from eyelens import _core, geometry, pipeline
from eyelens.errors import ParameterError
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
