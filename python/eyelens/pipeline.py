"""Run one scene: scene -> geometry -> mesh -> solver -> result.

>>> import eyelens
>>> result = eyelens.solve()          # the paper's baseline
>>> result["un_max_inward_center"]    # cm
"""
from __future__ import annotations

import threading
import time
from collections import OrderedDict, namedtuple
from concurrent.futures import Future
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from . import _core, post, provenance
from .errors import ParameterError, SolverError
from .result import Result
from .scene import Scene


class Stages:
    """Wall time per stage; stages that did not run stay at zero."""

    NAMES = ("mesh", "assembly", "factorization", "lens", "eye_solve", "spline", "stresses", "strip", "output")

    def __init__(self):
        self.t = {k: 0.0 for k in self.NAMES}
        self._start = time.perf_counter()

    @contextmanager
    def __call__(self, name):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.t[name] = self.t.get(name, 0.0) + time.perf_counter() - t0

    def report(self) -> dict:
        return {"wall_s": time.perf_counter() - self._start, "stages_s": dict(self.t)}


def as_scene(scene) -> Scene:
    if scene is None:
        return Scene()
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict):
        return Scene(scene)
    if isinstance(scene, (str, Path)):
        return Scene.from_toml(scene)
    raise ParameterError(f"scene: expected a Scene, dict or TOML path, got {type(scene).__name__}")


def lens_grid(R_lens: float, step: float) -> np.ndarray:
    n = max(int(round(R_lens / step)), 8)
    return np.linspace(0.0, R_lens, n + 1)


def lens_options(scene: Scene):
    return _core.LensOptions(rtol=scene["solver.rtol"], atol=scene["solver.atol"])


def coupling_options(scene: Scene):
    return _core.CouplingOptions(
        eps=scene["solver.eps"], max_iterations=scene["solver.max_iterations"],
        relaxation=scene["solver.relaxation"], omega=scene["solver.omega"],
        knot_spacing=scene["solver.knot_spacing"])


# -- caches: a mesh and a factorization per content, reused by every scene that shares them --
CacheInfo = namedtuple("CacheInfo", "hits misses maxsize currsize")


class BuildOnceCache:
    """A least-recently-used cache of values that are costly to build, shared by threads.

    Unlike ``functools.lru_cache``, which lets two threads build the same key at once, the first
    caller of a key builds it and later callers of that key wait for its value; different keys
    build concurrently. A build that raises caches nothing: its waiters get the same exception
    and the next caller builds anew.
    """

    def __init__(self, build, maxsize: int):
        self._build, self._maxsize = build, maxsize
        self._lock = threading.Lock()           # guards the fields below, never held while building
        self._values = OrderedDict()            # key -> value, the most recently used last
        self._pending = {}                      # key -> Future of the build under way
        self._hits = self._misses = 0

    def get(self, *key):
        """(value, built): ``built`` is True when this call built the value."""
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                self._hits += 1
                return self._values[key], False
            pending = self._pending.get(key)
            if pending is None:
                self._pending[key] = mine = Future()
        if pending is not None:
            return pending.result(), False      # another thread builds it
        try:
            value = self._build(*key)
        except BaseException as e:
            with self._lock:
                del self._pending[key]
            mine.set_exception(e)
            raise
        with self._lock:
            self._misses += 1
            self._values[key] = value
            if len(self._values) > self._maxsize:
                self._values.popitem(last=False)
            del self._pending[key]
        mine.set_result(value)
        return value, True

    def __call__(self, *key):
        return self.get(*key)[0]

    def cache_info(self) -> CacheInfo:
        with self._lock:
            return CacheInfo(self._hits, self._misses, self._maxsize, len(self._values))

    def cache_clear(self):
        """Forget the built values (a build under way still stores its own)."""
        with self._lock:
            self._values.clear()
            self._hits = self._misses = 0


MESH_KEYS = ("mesh.size", "mesh.surface_size", "mesh.interior_size", "mesh.lens_zone", "mesh.growth",
             "mesh.curved")


def mesh_key(scene: Scene) -> tuple:
    """Everything the mesh depends on (the key of the mesh cache)."""
    return (scene.eye_shape(),) + tuple(scene[k] for k in MESH_KEYS)


def eye_model_key(scene: Scene) -> tuple:
    """Everything the factorized eye depends on; E_eye of a homogeneous eye is not part of it."""
    return mesh_key(scene) + (scene["eye.nu"], scene["mesh.quadrature_degree"], _modulus_key(scene))


def _build_mesh(eye_shape, size, surface_size, interior_size, lens_zone, growth, curved):
    from .meshing import mesh_eye

    return mesh_eye(eye_shape, size=size, surface_size=surface_size, interior_size=interior_size,
                    lens_zone=lens_zone, growth=growth, curved=curved)


def _build_eye_model(*key):
    """The factorized eye, never changed once built (solves share it across threads).
    Homogeneous eyes share one unit-modulus factorization (modulus_key is None), which each
    solve views at its own modulus (Eye.at_modulus); the heterogeneous field is part of the key."""
    from .eye import Eye

    nu, quadrature_degree, modulus_key = key[-3:]
    mesh = _mesh(*key[:-3])
    E = 1.0
    if modulus_key is not None:
        from .modulus import HeterogeneousModulus

        E_cornea, ratio, E_cent = modulus_key
        E = HeterogeneousModulus(key[0], E_cornea=E_cornea, E_sclera_ratio=ratio, E_cent=E_cent)
    model = Eye(mesh, nu=nu, E=E, quadrature_degree=quadrature_degree)
    model.solve(np.zeros(2 * model.n_nodes))  # factorize now, so the timing is attributed here
    return model


_mesh = BuildOnceCache(_build_mesh, maxsize=8)
_eye_model = BuildOnceCache(_build_eye_model, maxsize=8)


def _modulus_key(scene: Scene):
    if not scene.heterogeneous:
        return None
    return (scene["eye.heterogeneous.E_cornea"], scene["eye.heterogeneous.sclera_ratio"],
            scene["eye.heterogeneous.E_cent"])


def clear_caches():
    _mesh.cache_clear()
    _eye_model.cache_clear()


def lens_dict(L) -> dict:
    d = {k: np.asarray(getattr(L, k)) for k in ("s", "R", "T", "eta_r", "eta_z", "eta_n", "p", "p_fd")}
    d["eta_abs"] = np.hypot(d["eta_r"], d["eta_z"])
    for k in ("Sigma", "p0", "p_edge", "R_edge", "shoot_iterations", "rhs_evaluations", "residual"):
        d[k] = getattr(L, k)
    return d


def surface_slopes(eye_shape, R, delta) -> dict:
    """H' and H'' of the surface the lens sat on, at the deformed lens points R."""
    _, h1, h2 = eye_shape.eval(R)
    if delta is not None:
        _, d1, d2 = delta.eval(np.asarray(R))
        h1, h2 = h1 + d1, h2 + d2
    return {"H_1": h1, "H_2": h2}


def solve(scene=None, *, progress=None) -> Result:
    """Solve a scene (a :class:`Scene`, a dict, a TOML path, or None for the baseline).

    ``progress(n, du, dp)`` is called after every coupling iteration, on the calling thread. Raises
    :class:`~eyelens.errors.SolverError` when the lens cannot conform to the eye at all;
    a coupling that stops without converging returns a result with ``converged = False``
    and ``stop_reason`` saying why.

    Threads: any number of threads may call this at once, with any scenes; each result is the
    one a serial call gives, bit for bit. The cached meshes and factorized eyes are built once
    per key (concurrent callers of a key wait for it) and never changed afterwards: a
    homogeneous eye's modulus is a per-call view of the unit-modulus factorization. The C++
    stages release the GIL, so threads overlap there; solves on one factorization take turns
    only in its triangular solves.
    """
    scene = as_scene(scene)
    st = Stages()
    eye_shape, lens_shape, tau = scene.eye_shape(), scene.lens_shape(), scene.thickness()
    grid = lens_grid(lens_shape.R_lens, scene["solver.lens_grid_step"])
    args = (eye_shape.core, lens_shape.core, tau.core, scene["lens.E"], scene["lens.nu"], list(grid))
    if scene.rigid:
        with st("lens"):
            L = _call(_core.solve_lens, eye_shape.core, None, *args[1:], lens_options(scene))
        lens = lens_dict(L)
        lens.update(surface_slopes(eye_shape, lens["R"], None))
        summary = {"converged": True, "iterations": 0, "stop_reason": "rigid eye: lens only",
                   **post.summary_numbers(lens, {}, {}), "n_vertices": 0, "n_dofs": 0, "warnings": []}
        return _finish(scene, st, summary, lens=lens)

    with st("mesh"):
        mesh = _mesh(*mesh_key(scene))
    model, built = _eye_model.get(*eye_model_key(scene))
    if built:  # not reused
        st.t["assembly"] += model.timings["assembly"]
        st.t["factorization"] += model.timings["analysis"] + model.timings["factorization"]
    if not scene.heterogeneous:
        model = model.at_modulus(scene["eye.E"])

    try:
        sol = _core.solve_coupled(model.solver, *args, lens_options(scene), coupling_options(scene), progress)
    except _core.SolverFailure as e:
        if e.kind == "mesh":  # too few surface nodes for the spline of H: an input problem
            raise ParameterError(f"mesh.size = {scene['mesh.size']} with solver.knot_spacing = "
                                 f"{scene['solver.knot_spacing']}: {e}") from None
        raise SolverError(str(e)) from None
    st.t["lens"] += sol.lens_seconds
    st.t["eye_solve"] += sol.eye_seconds
    st.t["spline"] += sol.spline_seconds

    with st("output"):
        lens = lens_dict(sol.lens)
        lens.update(surface_slopes(eye_shape, lens["R"], sol.delta))
        u = np.asarray(sol.u)
        prof = model.surface_profile(u, eye_shape)
        surface = {"r": prof["r"], "u_r": prof["u_r"], "u_z": prof["u_z"], "u_n": prof["u_n"],
                   "u_abs": prof["norm"]}
        fields = {"points": mesh.points, "triangles": mesh.triangles, "u": u}
        if scene["output.fields"]:
            fields["u_n"] = post.interior_normal_displacement(mesh.points, u, eye_shape)
    strip = {}
    if scene["output.stresses"]:
        with st("stresses"):
            S, S_eff = model.stresses(u)
        fields.update(S=S, S_eff=S_eff)
        if scene["output.strip"]:
            with st("strip"):
                strip = _strip(model, u, eye_shape, S, scene["output.strip_step"])
    with st("output"):
        summary = {"converged": sol.converged, "iterations": sol.iterations, "stop_reason": sol.stop_reason,
                   "lens_rtol": sol.lens_rtol,
                   **post.summary_numbers(lens, surface, fields),
                   "n_vertices": int(mesh.n_vertices), "n_dofs": int(model.n_dofs),
                   "max_edge_length": float(mesh.max_edge_length),
                   "eye_strain_max": post.eye_strain_max(model.solver.strains_at_quadrature(u))}
        summary["warnings"] = post.warnings_for(summary)
    history = {"du": np.asarray(sol.du), "dp": np.asarray(sol.dp), "omega": np.asarray(sol.omega)}
    if not scene["output.fields"]:
        fields = {}
    return _finish(scene, st, summary, lens=lens, surface=surface, fields=fields, strip=strip,
                   history=history)


STRIP_R_MAX = 1.0                         # foot points of the strip up to here [cm] (covers the lens zone)
STRIP_D = np.linspace(0.0, 0.05, 26)      # depths, 0.002 cm apart: 0.02 cm is a grid depth


def strip_radii(step: float, R_eye: float) -> np.ndarray:
    """Foot points 0, step, ... of the strip, up to min(1 cm, R_eye) (the end included)."""
    r_max = min(STRIP_R_MAX, R_eye)
    return np.linspace(0.0, r_max, max(int(round(r_max / step)), 1) + 1)


def _strip(model, u, eye_shape, S, step) -> dict:
    st = model.strip(u, eye_shape, STRIP_D, strip_radii(step, eye_shape.R_eye), S=S)
    return {"r": st["r"], "d": st["depths"], "S_tn": st["S_tn"], "S_tt": st["S_tt"], "S_eff": st["S_eff"],
            "S_eff_avg": st["S_eff_avg"]}


def _call(fn, *args):
    try:
        return fn(*args)
    except _core.SolverFailure as e:
        raise SolverError(str(e)) from None


def _finish(scene, st, summary, **groups) -> Result:
    summary.update(st.report())
    summary["provenance"] = provenance.record()
    return Result(scene=scene.to_dict(), summary=summary, **groups)
