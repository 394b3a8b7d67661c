"""Meshing the ocular domain Omega with gmsh: the size policy, the vertex and memory estimate
checked before gmsh starts, and :func:`mesh_eye`, which returns a :class:`~eyelens.mesh.Mesh`.

Omega and its boundaries Gamma_out, Gamma_in,h, Gamma_in,v: :mod:`eyelens.mesh`. Lengths are in cm.

Gamma_out is handed to gmsh as Catmull-Rom splines through many points of h (one spline per
smooth piece, with breaks at the limbus bounds and at lens_zone), so gmsh sees a smooth curve.
After ``setOrder(2)`` every node on Gamma_out, corner or mid-edge, is moved onto the exact h:
vertically where Gamma_out is a graph of moderate slope (cornea, limbus), radially about the
scleral centre on the sclera, where the average sclera turns vertical at R_eye (and the flat
sclera meets the bottom in a 16 degree wedge). The moves are of the size of the spline error
(at most ~1e-6 of the element size), and every curved element's Jacobian is checked
afterwards.

Element size (docs/derivations.md D15): ``size`` on Gamma_out for r <= lens_zone, growing linearly along
the surface to ``surface_size`` at R_eye, and growing inward by the factor ``growth`` per
element layer (a size that grows by (growth - 1) per unit distance), capped at
``interior_size``. By default the last two scale with ``size``, so one number sets the
resolution of a self-similar mesh family.
"""
from __future__ import annotations

import math
import os
import signal
import threading
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import ParameterError, check_range
from .geometry import EyeShape
from .mesh import Mesh
from .scene import check_key, default

# The defaults and ranges of size, surface_size, interior_size, growth and lens_zone are those
# of the scene keys mesh.* (eyelens.scene.KEYS); the sizes the mesher derives when unset:
SURFACE_RATIO = 7.5      # surface_size / size
INTERIOR_RATIO = 25.0    # interior_size / size
SURFACE_CAP = 0.1        # cm; caps keep the coarsest meshes resolving the domain (~1.2 cm)
INTERIOR_CAP = 0.25
MAX_VERTICES = 2_000_000
# Peak memory of a whole solve (gmsh meshing, P2 assembly, CHOLMOD factor, coupling, stresses)
# per mesh vertex: VmHWM after the solve minus after the imports, in a fresh process
# (bench/memory_per_vertex.py, bench/results/memory_per_vertex.md). Measured 12.8 / 13.2 /
# 13.9 kB at 2,848 / 30,015 / 87,202 vertices (growth 1.25) and 15.2 / 14.7 / 15.1 kB at
# 21,555 / 62,594 / 134,402 vertices (growth 1.02); gmsh alone takes 2.8-4.3 kB. The factor's
# fill grows like log(vertices): beyond ~1e6 vertices this is an estimate, not a bound.
BYTES_PER_VERTEX = 16_000
MEMORY_FRACTION = 0.75   # of the available memory a solve may plan to use
MEMORY_ENV = "EYELENS_MAX_MEMORY_GB"  # overrides the limit, in GB (1e9 bytes)
_SPLINE_SPACING = 0.00025  # cm between spline control points at size <= 0.004 (see _build_geometry)
_SPLINE_POINTS_PER_EDGE = 16  # coarser meshes: size / 16 apart, at most 0.002 cm

_GMSH_LOCK = threading.Lock()  # gmsh holds global state



# -- Gamma_out as pieces ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _Piece:
    r0: float
    r1: float
    sclera: bool      # on the scleral circle: parametrize and snap by angle
    in_lens_zone: bool


class _Surface:
    """Exact Gamma_out: points, arc-length-like sampling, and projection onto it."""

    def __init__(self, eye: EyeShape):
        self.eye = eye
        self.z_s, self.R_s = eye.z_s, eye.R_s

    def h(self, r):
        return self.eye.core.eval(np.asarray(r, dtype=float))[0]

    def sample(self, p: _Piece, spacing: float) -> np.ndarray:
        """Points (n, 2) on the piece from r0 to r1, about ``spacing`` apart along the curve."""
        if p.sclera:
            t0, t1 = self._angle(p.r0), self._angle(p.r1)
            n = max(8, math.ceil(self.R_s * (t0 - t1) / spacing))
            t = np.linspace(t0, t1, n + 1)
            pts = np.column_stack([self.R_s * np.cos(t), self.z_s + self.R_s * np.sin(t)])
        else:
            z0, z1 = self.h([p.r0, p.r1])
            n = max(8, math.ceil(math.hypot(p.r1 - p.r0, z1 - z0) / spacing))
            r = np.linspace(p.r0, p.r1, n + 1)
            pts = np.column_stack([r, self.h(r)])
        pts[0] = (p.r0, self.h(p.r0))    # the ends exactly as h gives them
        pts[-1] = (p.r1, self.h(p.r1))
        return pts

    def length(self, pieces) -> float:
        """Arc length [cm] of the given pieces (to ~1e-7 relative)."""
        pts = [self.sample(p, 0.002) for p in pieces]
        return float(sum(np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1)) for q in pts))

    def _angle(self, r):
        return math.atan2(float(self.h(r)) - self.z_s, r)

    def project(self, xy: np.ndarray, p: _Piece) -> np.ndarray:
        """Move points that lie (to spline accuracy) on the piece exactly onto Gamma_out."""
        out = xy.copy()
        if p.sclera:
            t = np.arctan2(xy[:, 1] - self.z_s, xy[:, 0])
            t = np.clip(t, self._angle(p.r1), self._angle(p.r0))
            out[:, 0] = self.R_s * np.cos(t)
            out[:, 1] = self.z_s + self.R_s * np.sin(t)
        else:
            r = np.clip(xy[:, 0], p.r0, p.r1)
            out[:, 0] = r
            out[:, 1] = self.h(r)
        for r_end in (p.r0, p.r1):   # gmsh puts the piece ends (geometry points) exactly
            end = np.array([r_end, float(self.h(r_end))])
            out[np.all(xy == end, axis=1)] = end
        return out


def _pieces(eye: EyeShape, lens_zone: float, breakpoints) -> list[_Piece]:
    cuts = sorted({0.0, eye.r_cornea, eye.r_sclera, lens_zone, eye.R_eye, *breakpoints})
    merged = [cuts[0]]
    for c in cuts[1:]:
        if c - merged[-1] > 1e-9:   # a cut within 1e-9 cm of another adds only a sliver edge
            merged.append(c)
    merged[-1] = eye.R_eye
    return [_Piece(a, b, a >= eye.r_sclera - 1e-12, b <= lens_zone + 1e-12)
            for a, b in zip(merged[:-1], merged[1:])]


# -- sizes -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Sizes:
    size: float
    surface_size: float
    interior_size: float
    growth: float
    lens_zone: float


def _check_sizes(eye, size, surface_size, interior_size, lens_zone, growth, breakpoints) -> _Sizes:
    size = check_key("mesh.size", size)
    size = default("mesh.size") if size is None else size
    surface_size, interior_size = check_key("mesh.surface_size", surface_size), check_key("mesh.interior_size", interior_size)
    growth, lens_zone = check_key("mesh.growth", growth), check_key("mesh.lens_zone", lens_zone)
    if interior_size is not None:
        check_range("mesh.interior_size", interior_size, size, 1.0, lo_name="mesh.size")
    if surface_size is None:
        surface_size = max(min(SURFACE_RATIO * size, SURFACE_CAP, interior_size or math.inf), size)
    check_range("mesh.surface_size", surface_size, size, 0.5, lo_name="mesh.size")
    if interior_size is None:
        interior_size = max(min(INTERIOR_RATIO * size, INTERIOR_CAP), surface_size)
    check_range("mesh.interior_size", interior_size, surface_size, 1.0, lo_name="mesh.surface_size")
    lens_zone = min(lens_zone, eye.R_eye)  # a lens zone reaching past the rim refines all of Gamma_out
    for b in breakpoints:
        check_range("mesh.breakpoints", b, 0.0, eye.R_eye, lo_open=True, hi_open=True,
                    hi_name="eye.R_eye")
    return _Sizes(float(size), float(surface_size), float(interior_size), float(growth),
                  float(lens_zone))


def _estimate_vertices(eye: EyeShape, s: _Sizes) -> float:
    """Rough vertex count (measured within 10 %) from the size field, before meshing.

    A layer-graded strip along a curve of length L with surface size s0 and a size growing by
    c = growth - 1 per unit distance holds about L / (c s0) vertices; the rest of Omega is filled
    at the interior size (1.15 / s^2 vertices per unit area for equilateral triangles).
    """
    c = s.growth - 1.0
    surf = _Surface(eye)
    pts = np.concatenate([surf.sample(p, 0.01) for p in _pieces(eye, s.lens_zone, ())])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    mid_r = 0.5 * (pts[1:, 0] + pts[:-1, 0])
    s_surf = _surface_size_at(mid_r, eye, s)
    strip = np.sum(seg / (c * s_surf))
    area = 0.5 * np.sum((pts[1:, 0] - pts[:-1, 0]) * (pts[1:, 1] + pts[:-1, 1] - 2 * eye.z_bottom))
    return 1.3 * strip + 1.15 * area / s.interior_size**2


def _check_cost(eye: EyeShape, s: _Sizes):
    """Refuse, before gmsh starts, a mesh with too many vertices or whose solve would not fit
    in memory (it would mesh for many minutes and then swap or be killed)."""
    n_est = _estimate_vertices(eye, s)
    if n_est > MAX_VERTICES:
        raise ParameterError(
            f"mesh.size = {s.size:g}: the mesh would have about {n_est:.3g} vertices, more than the "
            f"limit {MAX_VERTICES:.0e}; increase mesh.size (or mesh.interior_size / mesh.growth)")
    need = BYTES_PER_VERTEX * n_est
    limit, why = memory_limit()
    if need > limit:
        keys = ", ".join(f"mesh.{k} = {getattr(s, k):g}" for k in ("size", "surface_size", "interior_size", "growth"))
        raise ParameterError(
            f"{keys}: the mesh would have about {n_est:.3g} vertices and its solve would need about "
            f"{need / 1e9:.3g} GB, more than the {limit / 1e9:.3g} GB allowed ({why}); increase these sizes")


def memory_limit() -> tuple[float, str]:
    """Bytes a solve may use, and where that number comes from (for the message)."""
    env = os.environ.get(MEMORY_ENV)
    if env is None:
        avail = available_memory()
        return MEMORY_FRACTION * avail, (f"{MEMORY_FRACTION * 100:.0f} % of the {avail / 1e9:.3g} GB available; "
                                         f"{MEMORY_ENV} sets another limit")
    try:
        gb = float(env)
    except ValueError:
        gb = math.nan
    if not (math.isfinite(gb) and gb > 0):
        raise ParameterError(f"{MEMORY_ENV} = {env!r}: expected a positive number of GB")
    return gb * 1e9, f"{MEMORY_ENV} = {env}"


def available_memory() -> float:
    """Bytes the system can give without swapping: MemAvailable, or free pages where there is
    no /proc, less by a cgroup's (container's) own limit."""
    try:
        with open("/proc/meminfo") as f:
            avail = next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError, IndexError):
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    return float(min(avail, _cgroup_headroom()))


def _cgroup_headroom() -> float:
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),   # cgroup v2
                         ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit) as a, open(usage) as b:
                return float(int(a.read()) - int(b.read()))
        except (OSError, ValueError):  # absent, or "max" (no limit)
            continue
    return math.inf


def _surface_size_at(r, eye, s: _Sizes):
    """Target size on Gamma_out at radius r: `size` in the lens zone, then a linear ramp."""
    span = max(eye.R_eye - s.lens_zone, 1e-12)
    t = np.clip((np.asarray(r) - s.lens_zone) / span, 0.0, 1.0)
    return s.size + (s.surface_size - s.size) * t


# -- gmsh ------------------------------------------------------------------------------------------
def mesh_eye(eye: EyeShape, size: float | None = None, *, surface_size: float | None = None,
             interior_size: float | None = None, lens_zone: float = default("mesh.lens_zone"),
             growth: float = default("mesh.growth"), breakpoints=(), curved: bool = default("mesh.curved")) -> Mesh:
    """Mesh the ocular domain of ``eye`` with 6-node triangles whose curved edges follow h.

    Parameters
    ----------
    eye : EyeShape
    size : float
        Element size on Gamma_out for r <= lens_zone [cm]; the resolution parameter
        (None: the scene's default mesh.size, 0.0026, about 2,800 vertices for the average eye).
        The ranges of every size are the scene keys' (mesh.size, ... in eyelens.scene.KEYS),
        and each size must be at least the one before it.
    surface_size : float, optional
        Element size on Gamma_out at r = R_eye [cm] (default 7.5 * size, at most 0.1 and
        at most interior_size).
    interior_size : float, optional
        Largest element size, reached deep inside [cm] (default 25 * size, at most 0.25).
    lens_zone : float
        Radius up to which Gamma_out is meshed at ``size`` [cm]; values >= R_eye refine all of it.
    growth : float
        Ratio of the sizes of successive element layers going inward from Gamma_out.
    breakpoints : sequence of float
        Extra radii in (0, R_eye) at which Gamma_out gets a mesh vertex (r_cornea, r_sclera
        and lens_zone always get one).
    curved : bool
        True: isoparametric elements, the mid node of each Gamma_out edge on h (the boundary
        is exact to ~1e-8 cm). False: straight-sided P2 elements, every mid node at its chord
        midpoint (the boundary is the polygon through the vertices, which lie on h; its
        distance from h is about size^2 * curvature / 8).

    Returns
    -------
    Mesh

    Raises
    ------
    ParameterError
        For sizes out of range, a mesh that would exceed ~2e6 vertices or whose solve would
        need more memory than :func:`memory_limit` allows (both estimated before gmsh starts),
        or elements too coarse for the curvature of Gamma_out (a curved triangle would be inverted).

    Notes
    -----
    gmsh keeps global state: calls are serialized by a lock, and if the caller has already
    initialized gmsh, its session is reused (a temporary model, removed afterwards) and this
    function's options stay set. The same input gives the same mesh (single-threaded gmsh,
    fixed options) for a given gmsh version.
    """
    if not isinstance(eye, EyeShape):
        raise ParameterError(f"eye: expected an EyeShape, got {type(eye).__name__}")
    curved = check_key("mesh.curved", curved)
    s = _check_sizes(eye, size, surface_size, interior_size, lens_zone, growth, tuple(breakpoints))
    _check_cost(eye, s)
    pieces = _pieces(eye, s.lens_zone, tuple(breakpoints))
    with _GMSH_LOCK:
        raw = _run_gmsh(eye, pieces, s)
    return _assemble(eye, pieces, raw, _meta(eye, s, pieces, bool(curved)))


def _meta(eye, s: _Sizes, pieces, curved: bool) -> dict:
    return {"eye": {k: getattr(eye, k) for k in
                    ("K_c", "e2", "R_s", "R_eye", "r_cornea", "r_sclera", "sag", "sag_chord", "limbus")},
            "size": s.size, "surface_size": s.surface_size, "interior_size": s.interior_size,
            "growth": s.growth, "lens_zone": s.lens_zone, "curved": curved,
            "surface_breaks": [p.r0 for p in pieces[1:]]}


def _run_gmsh(eye: EyeShape, pieces, s: _Sizes) -> dict:
    import gmsh

    own = not gmsh.isInitialized()
    if own:
        pipe = signal.getsignal(signal.SIGPIPE)
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        # gmsh resets SIGPIPE to its default (kill the process); Python's own setting makes a
        # write to a closed pipe raise instead, so put it back (possible in the main thread only).
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGPIPE, pipe)
    try:
        gmsh.model.add("eyelens_omega")
        _set_options(gmsh)
        curves = _build_geometry(gmsh, eye, pieces, s.size)
        _size_field(gmsh, eye, curves, pieces, s)
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.setOrder(2)
        return _extract(gmsh, curves)
    finally:
        gmsh.model.remove()
        if own:
            gmsh.finalize()


def _set_options(gmsh):
    opt = gmsh.option.setNumber
    opt("General.Terminal", 0)
    opt("General.Verbosity", 1)
    opt("General.NumThreads", 1)        # single thread: identical meshes run to run
    opt("Mesh.MaxNumThreads1D", 1)
    opt("Mesh.MaxNumThreads2D", 1)
    opt("Mesh.Algorithm", 6)            # Frontal-Delaunay: well-shaped graded triangles
    opt("Mesh.MeshSizeExtendFromBoundary", 0)
    opt("Mesh.MeshSizeFromPoints", 0)
    opt("Mesh.MeshSizeFromCurvature", 0)
    opt("Mesh.ElementOrder", 1)
    opt("Mesh.SecondOrderLinear", 0)    # mid nodes on the (spline) geometry
    opt("Mesh.HighOrderOptimize", 0)
    # The 1-D mesher integrates 1/size along each curve to this relative accuracy; gmsh's
    # default 1e-9 costs ~2 s at 50k vertices for no visible change in the node placement.
    opt("Mesh.LcIntegrationPrecision", 1e-5)


def spline_spacing(size: float) -> float:
    """Control-point spacing of the Gamma_out splines [cm] for the surface element size ``size``.

    The nodes are projected onto the exact h afterwards, so the spline only has to be accurate
    on the scale of an element: at most size / 16 (a spline error <~ 1e-5 size at the limbus),
    never coarser than 0.002 cm nor finer than 0.00025 cm. Coarse meshes would otherwise spend
    half their meshing time creating thousands of gmsh points.
    """
    return min(max(_SPLINE_SPACING, size / _SPLINE_POINTS_PER_EDGE), 0.002)


def _build_geometry(gmsh, eye, pieces, size) -> dict:
    """Counter-clockwise loop: axis downward, bottom rightward, Gamma_out right to left.

    Each piece of Gamma_out is a Catmull-Rom spline (built-in kernel) through points of h
    Delta = spline_spacing(size) apart. Its error is largest in the end segments, ~0.6 Delta^2
    kappa (measured node moves onto h: <= 2e-10 cm at size 0.004, <= 5e-8 cm = 1e-6 size at
    size 0.03 and 0.05, over every eye preset). An OpenCASCADE spline with exact tangents is
    more accurate with fewer points but made the 2-D meshing 4-60 times slower.
    """
    geo = gmsh.model.geo
    surf = _Surface(eye)
    ends = {}

    def point(r, z):
        if (r, z) not in ends:
            ends[(r, z)] = geo.addPoint(r, z, 0.0)
        return ends[(r, z)]

    out = []
    for p in pieces:
        pts = surf.sample(p, spline_spacing(size))
        inner = [geo.addPoint(x, y, 0.0) for x, y in pts[1:-1]]
        out.append(geo.addSpline([point(*pts[0])] + inner + [point(*pts[-1])]))
    apex = point(0.0, float(surf.h(0.0)))
    origin = point(0.0, eye.z_bottom)
    rim = point(eye.R_eye, float(surf.h(eye.R_eye)))
    axis = geo.addLine(apex, origin)
    bottom = geo.addLine(origin, rim)
    loop = geo.addCurveLoop([axis, bottom] + [-c for c in reversed(out)])
    geo.addPlaneSurface([loop])
    geo.synchronize()
    return {"out": out, "axis": axis, "bottom": bottom}


def _size_field(gmsh, eye, curves, pieces, s: _Sizes):
    """Background size: min over (lens-zone strip, far strip), capped at interior_size."""
    f = gmsh.model.mesh.field
    c = s.growth - 1.0
    surf = _Surface(eye)
    lens = [(t, p) for t, p in zip(curves["out"], pieces) if p.in_lens_zone]
    far = [(t, p) for t, p in zip(curves["out"], pieces) if not p.in_lens_zone]

    def distance(part):
        d = f.add("Distance")
        f.setNumbers(d, "CurvesList", [t for t, _ in part])
        # gmsh measures the distance to sample points (here size/2 apart), which overstates it
        # by at most size/4 near the curve: a size error below (growth - 1)/4 * size.
        f.setNumber(d, "Sampling", math.ceil(surf.length([p for _, p in part]) / (0.5 * s.size)) + 2)
        return d

    near = f.add("MathEval")
    f.setString(near, "F", f"{s.size!r} + {c!r}*F{distance(lens)}")
    fields = [near]
    if far:
        # On the far part the surface size ramps linearly with the distance from the start
        # point (lens_zone, h(lens_zone)), reaching surface_size at the rim.
        start = gmsh.model.getBoundary([(1, far[0][0])], oriented=False)
        start = min((abs(t) for _, t in start), key=lambda t: gmsh.model.getValue(0, t, [])[0])
        d_p = f.add("Distance")
        f.setNumbers(d_p, "PointsList", [start])
        x0 = np.array(gmsh.model.getValue(0, start, [])[:2])
        span = float(np.linalg.norm(x0 - (eye.R_eye, eye.z_bottom)))
        ramp = (s.surface_size - s.size) / span
        fall = f.add("MathEval")
        f.setString(fall, "F", f"{s.size!r} + {ramp!r}*F{d_p} + {c!r}*F{distance(far)}")
        fields.append(fall)
    both = f.add("Min")
    f.setNumbers(both, "FieldsList", fields)
    f.setAsBackgroundMesh(both)
    gmsh.option.setNumber("Mesh.MeshSizeMax", s.interior_size)
    gmsh.option.setNumber("Mesh.MeshSizeMin", s.size)


def _extract(gmsh, curves) -> dict:
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    types, _, enodes = gmsh.model.mesh.getElements(2)
    if list(types) != [9]:
        raise RuntimeError(f"gmsh produced element types {list(types)}, expected only 6-node triangles")

    def lines(curve):
        t, _, n = gmsh.model.mesh.getElements(1, curve)
        if list(t) != [8]:
            raise RuntimeError(f"gmsh produced line types {list(t)} on curve {curve}, expected 3-node lines")
        return np.asarray(n[0], dtype=np.int64).reshape(-1, 3)

    return {"tags": np.asarray(tags, dtype=np.int64), "xy": np.asarray(xyz).reshape(-1, 3)[:, :2],
            "tri": np.asarray(enodes[0], dtype=np.int64).reshape(-1, 6),
            "out": [lines(c) for c in curves["out"]],
            "axis": lines(curves["axis"]), "bottom": lines(curves["bottom"])}


# -- from gmsh tags to a compact, checked Mesh -----------------------------------------------------
def _assemble(eye: EyeShape, pieces, raw, meta: dict) -> Mesh:
    tag_xy = np.zeros((raw["tags"].max() + 1, 2))
    tag_xy[raw["tags"]] = raw["xy"]
    tri = raw["tri"]
    # Compact: corners first, then mids; spline control points (used by no triangle) drop out.
    corners, mids = np.unique(tri[:, :3]), np.unique(tri[:, 3:])
    new = np.full(tag_xy.shape[0], -1, dtype=np.int64)
    new[corners] = np.arange(corners.size)
    new[mids] = corners.size + np.arange(mids.size)
    points = tag_xy[np.concatenate([corners, mids])]
    tri = new[tri]
    surf = _Surface(eye)
    edges = []
    for p, lines in zip(pieces, raw["out"]):
        e = new[lines]
        if np.any(e < 0):
            raise RuntimeError("gmsh: a node on Gamma_out belongs to no triangle")
        points[e.ravel()] = surf.project(points[e.ravel()], p)
        edges.append(e)
    if not meta["curved"]:
        # Also the interior mids: gmsh put them halfway between the corners before the surface
        # corners moved (by the spline error), so they would sit ~1e-11 cm off their chords.
        for a, b, m in ((0, 1, 3), (1, 2, 4), (2, 0, 5)):
            points[tri[:, m]] = 0.5 * (points[tri[:, a]] + points[tri[:, b]])
    edges = _order_surface(points, np.concatenate(edges))
    tri = _orient(points, tri)
    _check_valid(points, tri, meta["size"])
    axis = np.unique(new[raw["axis"]])
    bottom = np.unique(new[raw["bottom"]])
    points[axis, 0] = 0.0               # exactly on the axis (gmsh may leave 1e-17 offsets)
    points[bottom, 1] = eye.z_bottom
    axis = axis[np.argsort(points[axis, 1])]
    bottom = bottom[np.argsort(points[bottom, 0])]
    return Mesh(points=points, triangles=tri, surface_edges=edges, axis_nodes=axis,
                bottom_nodes=bottom, n_vertices=int(corners.size), meta=meta)


def _order_surface(points, e):
    swap = points[e[:, 0], 0] > points[e[:, 1], 0]
    e[swap, 0], e[swap, 1] = e[swap, 1], e[swap, 0].copy()
    return e[np.argsort(points[e[:, 0], 0], kind="stable")]


def _orient(points, tri):
    c = points[tri[:, :3]]
    signed = ((c[:, 1, 0] - c[:, 0, 0]) * (c[:, 2, 1] - c[:, 0, 1])
              - (c[:, 2, 0] - c[:, 0, 0]) * (c[:, 1, 1] - c[:, 0, 1]))
    flip = signed < 0
    # Swapping v1 and v2 swaps m01 and m20; m12 stays.
    tri[flip] = tri[flip][:, [0, 2, 1, 5, 4, 3]]
    return tri


# 7-point degree-5 rule points plus the three corners: where det J must be positive.
_CHECK_POINTS = np.array([
    [1 / 3, 1 / 3], [0.101286507323456, 0.101286507323456], [0.797426985353087, 0.101286507323456],
    [0.101286507323456, 0.797426985353087], [0.470142064105115, 0.059715871789770],
    [0.470142064105115, 0.470142064105115], [0.059715871789770, 0.470142064105115],
    [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def _check_valid(points, tri, size):
    """Curved elements invert where Gamma_out bends sharply on the scale of an element."""
    det = _core.p2_jacobian_determinants(points, tri, _CHECK_POINTS)
    bad = np.flatnonzero(np.min(det, axis=1) <= 0)
    if bad.size:
        r, z = points[tri[bad[0], 0]]
        raise ParameterError(
            f"mesh.size = {size}: {bad.size} curved triangles would be inverted (first near r = {r:.4g}, "
            f"z = {z:.4g} cm), the ocular surface bends too sharply for this element size; "
            "decrease mesh.size (or mesh.surface_size)")
