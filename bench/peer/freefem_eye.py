"""The eye as the paper's pipeline solved it: one FreeFem++ process per coupling iteration.

Python writes the pressure samples to a file, runs ``FreeFem++ -nw -v 0 eye.edp``, and reads
the displacement back; every run re-reads the mesh, re-assembles and re-factorizes, as a
script called once per iteration does.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .ffmesh import FFMesh, write_msh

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


class FreeFemEye:
    """Eye solver driving FreeFem++ through files in ``workdir``."""

    def __init__(self, mesh: FFMesh, workdir, E_eye: float, nu: float, freefem: str | None = None):
        self.freefem = freefem or find_freefem()
        if self.freefem is None:
            raise RuntimeError("FreeFem++ not found on PATH (set $FREEFEM)")
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.mesh_file = write_msh(mesh, self.workdir / "eye.msh")
        self.E, self.nu = E_eye, nu
        self.runs = 0

    def solve(self, r_k, P_k, r_cut: float) -> EyeSolution:
        """Solve under P_out = linear interpolant of (r_k, P_k) on [0, r_cut], 0 beyond."""
        load = self.workdir / "load.txt"
        with open(load, "w") as f:
            f.write(f"{len(r_k)} {r_cut:.17g}\n")
            f.writelines(f"{r:.17g} {p:.17g}\n" for r, p in zip(r_k, P_k))
        cmd = [self.freefem, "-nw", "-v", "0", str(EDP), "-mesh", str(self.mesh_file),
               "-load", str(load), "-out", str(self.workdir), "-E", repr(self.E), "-nu", repr(self.nu)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        process_s = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"FreeFem++ failed (code {proc.returncode}):\n{proc.stdout[-2000:]}\n"
                               f"{proc.stderr[-2000:]}")
        self.runs += 1
        return self._read(process_s)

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
                           float(info[1]), process_s, float(info[3]))
