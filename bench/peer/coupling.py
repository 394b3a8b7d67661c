"""The staggered coupling loop of the paper ("Numerical methods", steps 1-5), in Python.

n = 1, 2, ...: lens on the smoothed H^{n-1} -> p^n on the lens grid -> P_out^n samples at the
eye reference radii chi(s_j), found by inverting R = r + u_r^{n-1}(r, h(r)) on the surface
points (docs/derivations.md D9) -> FreeFem++ -> u^n -> delta_i = h(r_i) + u_z - h(R_i) -> even LSQ spline
(docs/derivations.md D10) -> H^n = h + delta^n. Stop when max(rel du, rel dp) < eps, tested from n = 2
(docs/derivations.md D11): du over the P2 nodes (Euclidean norm per node), dp on the fixed lens grid.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .spline import EvenSpline


@dataclass
class PeerResult:
    converged: bool
    iterations: int
    lens: object                 # the last LensResult (on H^{n-1})
    eye: object                  # the last EyeSolution
    surface: dict                # r, u_r, u_z, u_n on Gamma_out (sorted by r) [cm]
    du: list = field(default_factory=list)
    dp: list = field(default_factory=list)
    wall_s: float = 0.0          # whole loop (setup excluded; see peer_freefem.py)
    freefem_s: float = 0.0       # FreeFem processes, start-up included
    freefem_clock_s: float = 0.0  # FreeFem's own clock inside the script
    lens_s: float = 0.0          # scipy lens solves
    python_s: float = 0.0        # everything else: files, maps, splines, norms
    per_iteration: list = field(default_factory=list)  # (freefem, lens, python) per iteration


def surface_map(surface, sol, R_eye):
    """(r_i, R_i, delta_i) on the surface points whose deformed R_i stays inside [0, R_eye)."""
    R = sol.r + sol.u_r
    keep = R < R_eye
    r, R, uz = sol.r[keep], R[keep], sol.u_z[keep]
    if np.any(np.diff(R) <= 0):
        i = int(np.argmin(np.diff(R)))
        raise RuntimeError(f"r -> r + u_r is not increasing near r = {r[i]:.6g} cm")
    delta = surface.h_vec(r) + uz - surface.h_vec(R)  # exact h(r_i), not the chord's z
    return r, R, delta


def normal_displacement(surface, r, u_r, u_z):
    """u . n with n = (-h', 1)/sqrt(1 + h'^2), the exact outward normal of Gamma_out."""
    hp = surface.dh_vec(r)
    with np.errstate(invalid="ignore"):
        w = np.sqrt(1.0 + hp * hp)
        return np.where(np.isinf(hp), u_r, (u_z - hp * u_r) / w)


def run(lens, eye, surface, eps=1e-6, max_iterations=100, knot_spacing=0.04, x_max=0.95,
        progress=None) -> PeerResult:
    """Couple a :class:`peer.lens.Lens` and a :class:`peer.freefem_eye.FreeFemEye`."""
    t_start = time.perf_counter()
    out = PeerResult(False, 0, None, None, {})
    delta = None
    map_r = map_R = None           # u^0 = 0: the identity map
    u_prev = p_prev = None
    for n in range(1, max_iterations + 1):
        t0 = time.perf_counter()
        L = lens.solve(delta)                                   # 1) lens on H^{n-1}
        t_lens = time.perf_counter() - t0

        if map_r is None:                                       # 2) P_out^n samples
            chi, r_cut = L.R.copy(), L.R_edge
        else:
            chi = np.interp(L.R, map_R, map_r)
            r_cut = float(np.interp(L.R_edge, map_R, map_r))
        sol = eye.solve(chi, L.p, r_cut)                        # 3) FreeFem++

        u = sol.nodal                                           # 5) convergence (from n = 2)
        du = dp = float("nan")
        if n >= 2:
            du = np.max(np.linalg.norm(u - u_prev, axis=1)) / np.max(np.linalg.norm(u_prev, axis=1))
            dp = np.max(np.abs(L.p - p_prev)) / np.max(np.abs(p_prev))
            out.du.append(du)
            out.dp.append(dp)
        u_prev, p_prev = u, L.p

        map_r, map_R, d = surface_map(surface, sol, surface.R_eye)  # 4) H^n = h + delta^n
        delta = EvenSpline(map_R, d, spacing=knot_spacing, x_max=x_max)

        t_iter = time.perf_counter() - t0
        out.per_iteration.append((sol.process_s, t_lens, t_iter - t_lens - sol.process_s))
        out.freefem_clock_s += sol.freefem_s
        out.iterations, out.lens, out.eye = n, L, sol
        if progress:
            progress(n, du, dp)
        if n >= 2 and max(du, dp) < eps:
            out.converged = True
            break
    out.wall_s = time.perf_counter() - t_start
    out.freefem_s = sum(x[0] for x in out.per_iteration)
    out.lens_s = sum(x[1] for x in out.per_iteration)
    out.python_s = out.wall_s - out.freefem_s - out.lens_s
    sol = out.eye
    out.surface = {"r": sol.r, "u_r": sol.u_r, "u_z": sol.u_z,
                   "u_n": normal_displacement(surface, sol.r, sol.u_r, sol.u_z)}
    return out
