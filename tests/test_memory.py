"""Repeated solves in one process do not grow its memory (the C++ core's allocations, the
factorization cache and the bindings all give back what a solve takes).

The resident set is read from /proc/self/statm after a warm-up (caches filled, allocator
arenas grown). The bounds are far below what one solve allocates and drops, so a leak of any
per-solve buffer would exceed them within the loop.
"""
import gc
import os
import sys

import pytest

import eyelens
from eyelens import Scene, _core
from eyelens import pipeline as P
from eyelens.lens import default_grid

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")
MIB = 2**20


def rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / MIB


SCENE = Scene({}, **{"accuracy": "fast", "output.strip": False})


def test_repeated_pipeline_solves_keep_memory_flat():
    for k in range(3):                         # warm-up: mesh, factorization, allocator
        eyelens.solve(SCENE.replace(**{"lens.E": 0.1 * (k + 1)}))
    gc.collect()
    before = rss_mib()
    for n in range(40):
        r = eyelens.solve(SCENE.replace(**{"lens.E": 0.1 + 0.05 * n}))
        assert r.converged
        del r
    gc.collect()
    # One solve of this mesh (the fast preset's) creates ~1 MB of result arrays (fields, stresses,
    # profiles); 40 of them leaked would be ~40 MB. 4 MB allows allocator slack only.
    assert rss_mib() - before < 4.0


def test_repeated_core_solves_keep_memory_flat():
    eye_shape, lens_shape, tau = SCENE.eye_shape(), SCENE.lens_shape(), SCENE.thickness()
    grid = list(default_grid(lens_shape.R_lens, SCENE["solver.lens_grid_step"]))
    model = P._eye_model(*P.eye_model_key(SCENE)).at_modulus(SCENE["eye.E"])  # the cache holds E = 1
    lens_opt, opt = P.lens_options(SCENE), P.coupling_options(SCENE)

    def once():
        # E = 200 (E_lens = 40 MPa): Anderson with its trust region and ~15 iterations.
        sol = _core.solve_coupled(model.solver, eye_shape.core, lens_shape.core, tau.core, 40.0, 0.49,
                                  grid, lens_opt, opt)
        assert sol.converged, sol.stop_reason
        _core.solve_lens(eye_shape.core, None, lens_shape.core, tau.core, 0.1, 0.49, grid, lens_opt)

    for _ in range(5):
        once()
    gc.collect()
    before = rss_mib()
    for _ in range(150):
        once()
    gc.collect()
    # Each coupled solve allocates the Anderson history (2 x 20 x 2N doubles = 0.7 MB here) and
    # a lens profile of 351 points x 8 arrays (22 kB) per iteration; 150 solves leaking even one
    # lens profile each would add 3 MB. 1 MB is allocator slack.
    assert rss_mib() - before < 1.0
