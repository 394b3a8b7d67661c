"""The eye as the paper's pipeline solved it: one FreeFem++ process per coupling iteration.

Python writes the pressure samples to a file, runs ``FreeFem++ -nw -v 0 eye.edp``, and reads
the displacement back; every run re-reads the mesh, re-assembles and re-factorizes, as a
script called once per iteration does.

The load jumps from p_edge to 0 at the eye radius r_cut of the lens edge, inside some surface
edge. FreeFem's ``int1d`` only has fixed Gauss rules, which smear that jump (1.6e-3 of max |u_n|
near the edge on a 0.004 cm mesh). With ``exact_jump`` (default) Python passes, for the Gauss
points of that one edge, factors that make the rule exact for the loaded part only, as eyelens
does by splitting the edge (docs/derivations.md D8.4, D9).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.polynomial.legendre import leggauss

from .ffmesh import SURFACE, FFMesh, write_msh

HERE = Path(__file__).resolve().parent
EDP = HERE / "eye.edp"


def find_freefem() -> str | None:
    """Path of the FreeFem++ executable (``$FREEFEM`` or PATH), or None."""
    exe = os.environ.get("FREEFEM", "FreeFem++")
    return shutil.which(exe)


@dataclass
class EyeSolution:
    r: np.ndarray           # surface points (vertices and chord midpoints), sorted by r [cm]
    z: np.ndarray
    u_r: np.ndarray         # displacement there [cm]
    u_z: np.ndarray
    nodal: np.ndarray       # (n_nodes, 2) P2 nodal values, FreeFem's numbering
    u_max: float            # max over nodes of |u| [cm]
    process_s: float        # wall time of the FreeFem process, start-up included
    freefem_s: float        # FreeFem's own clock() from start of script to end of output
    check: float            # FreeFem's integral of (load cut-off) x ds over the surface


class FreeFemEye:
    """Eye solver driving FreeFem++ through files in ``workdir``."""

    def __init__(self, mesh: FFMesh, workdir, E_eye: float, nu: float, freefem: str | None = None,
                 exact_jump: bool = True):
        self.freefem = freefem or find_freefem()
        if self.freefem is None:
            raise RuntimeError("FreeFem++ not found on PATH (set $FREEFEM)")
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.mesh_file = write_msh(mesh, self.workdir / "eye.msh")
        self.E, self.nu = E_eye, nu
        self.exact_jump = exact_jump
        e = mesh.edges[mesh.edge_labels == SURFACE]
        a, b = mesh.points[e[:, 0]], mesh.points[e[:, 1]]
        swap = a[:, 0] > b[:, 0]
        self._A = np.where(swap[:, None], b, a)  # surface chords, left end first
        self._B = np.where(swap[:, None], a, b)
        self.runs = 0

    def solve(self, r_k, P_k, r_cut: float) -> EyeSolution:
        """Solve under P_out = linear interpolant of (r_k, P_k) on [0, r_cut], 0 beyond."""
        load = self.workdir / "load.txt"
        with open(load, "w") as f:
            f.write(f"{len(r_k)} {r_cut:.17g}\n")
            f.writelines(f"{r:.17g} {p:.17g}\n" for r, p in zip(r_k, P_k))
            jump = self.jump_factors(r_cut) if self.exact_jump else []
            f.write(f"{len(jump)}\n")
            f.writelines(f"{x:.17g} {y:.17g} {c:.17g}\n" for x, y, c in jump)
        cmd = [self.freefem, "-nw", "-v", "0", str(EDP), "-mesh", str(self.mesh_file),
               "-load", str(load), "-out", str(self.workdir), "-E", repr(self.E), "-nu", repr(self.nu)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        process_s = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"FreeFem++ failed (code {proc.returncode}):\n{proc.stdout[-2000:]}\n"
                               f"{proc.stderr[-2000:]}")
        self.runs += 1
        sol = self._read(process_s)
        if self.exact_jump:
            want = self.loaded_moment(r_cut)
            if abs(sol.check - want) > 1e-10 * want:
                raise RuntimeError(f"FreeFem load cut-off: int x ds = {sol.check!r}, expected {want!r} "
                                   "(the jump-edge Gauss points were not matched)")
        return sol

    def jump_factors(self, r_cut: float):
        """[(x_q, y_q, c_q)] on the chord containing r_cut: sum_q w_q c_q f(t_q) equals the
        integral of f over the loaded fraction [0, tau] for polynomials of degree <= 4."""
        inside = (self._A[:, 0] < r_cut) & (self._B[:, 0] > r_cut)
        if not inside.any():
            return []  # r_cut on a vertex: the cut-off of each Gauss point is exact
        k = int(np.argmax(inside))
        A, B = self._A[k], self._B[k]
        tau = (r_cut - A[0]) / (B[0] - A[0])
        t, w = leggauss(5)
        t, w = (t + 1) / 2, w / 2       # FreeFem's qf5pE on [0, 1]
        V = np.vander(t, 5, increasing=True)
        W = np.linalg.solve(V.T, tau ** np.arange(1, 6) / np.arange(1, 6))
        return [(*(A + tq * (B - A)), cq) for tq, cq in zip(t, W / w)]

    def loaded_moment(self, r_cut: float) -> float:
        """Exact integral of r ds over the surface chords up to r_cut (the FreeFem check)."""
        A, B = self._A, self._B
        L = np.hypot(*(B - A).T)
        dr = B[:, 0] - A[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(dr > 0, np.clip((r_cut - A[:, 0]) / dr, 0.0, 1.0), 1.0 * (A[:, 0] <= r_cut))
        end = A[:, 0] + frac * (B[:, 0] - A[:, 0])
        return float(np.sum(L * frac * 0.5 * (A[:, 0] + end)))

    def _read(self, process_s: float) -> EyeSolution:
        s = np.loadtxt(self.workdir / "surface.txt")
        s = s[np.argsort(s[:, 0], kind="stable")]
        tok = (self.workdir / "dofs.txt").read_text().split()
        n = int(tok[0])
        ur = np.array(tok[1:1 + n], dtype=float)
        uz = np.array(tok[2 + n:2 + 2 * n], dtype=float)
        if int(tok[1 + n]) != n:
            raise RuntimeError("dofs.txt: the two components differ in length")
        info = (self.workdir / "info.txt").read_text().split()
        return EyeSolution(s[:, 0], s[:, 1], s[:, 2], s[:, 3], np.column_stack([ur, uz]),
                           float(info[1]), process_s, float(info[3]), float(info[4]))
