"""Speed and memory of the axisymmetric P2 eye solver against the number of unknowns.

For graded meshes of the average eye (``tests/_meshes.eye_mesh``: the project mesher if
present, otherwise a simple gmsh mesh) from ~2,800 vertices to more than 200k dofs, measure

* assembly, CHOLMOD ordering analysis, numeric factorization and one solve (median of 5),
  and the peak resident memory of the process doing them;
* the same matrix and right-hand side solved with ``scipy.sparse.linalg.spsolve`` (SuperLU),
  its time, peak memory and the difference of the two solutions.

Each measurement runs in a fresh subprocess so that ``ru_maxrss`` is that run's peak.
Usage: ``PYTHONPATH=python python bench/eye_speed.py [--sizes 0.008 0.004 ...] [--no-scipy]``.
Prints a Markdown table.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
R_EDGE = 0.7213  # lens-edge radius on the average eye (docs/derivations.md D9)


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def suction(r):
    return 3.05e-5 - 2.2e-4 * r**2 + 2.9e-4 * r**4


def run_core(mesh_file: str, out_file: str):
    from eyelens.eye import Eye

    d = np.load(mesh_file)
    mesh = type("Mesh", (), {k: d[k] for k in d.files})
    base = peak_mib()
    t0 = time.perf_counter()
    eye = Eye(mesh, nu=0.49, E=0.2)
    t_build = time.perf_counter() - t0
    r = np.linspace(0, R_EDGE, 722)
    f = eye.load(r, suction(r), R_EDGE)
    u = eye.solve(f)                      # analysis + factorization + first solve
    t_solve = []
    for _ in range(5):
        t0 = time.perf_counter()
        u = eye.solve(f)
        t_solve.append(time.perf_counter() - t0)
    peak = peak_mib()                     # before the matrix is copied out for scipy
    data, indices, indptr, shape = eye.solver.assembled_matrix()
    free = np.asarray(eye.solver.free_dofs())
    np.savez(out_file + ".system.npz", data=data, indices=indices, indptr=indptr, shape=shape,
             rhs=f[free], x=u.ravel()[free])
    tm = eye.timings
    json.dump({"build": t_build, "assembly": tm["assembly"], "analysis": tm["analysis"],
               "factorization": tm["factorization"], "solve": float(np.median(t_solve)),
               "peak_mib": peak, "base_mib": base, "n_dofs": eye.n_dofs,
               "max_u_um": float(np.abs(u).max() * 1e4)}, open(out_file, "w"))


def run_scipy(system_file: str, out_file: str):
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    d = np.load(system_file)
    A = sp.csc_matrix((d["data"], d["indices"], d["indptr"]), shape=tuple(d["shape"]))
    b = d["rhs"]
    base = peak_mib()
    t0 = time.perf_counter()
    x = spsolve(A, b)
    t = time.perf_counter() - t0
    rel = float(np.abs(x - d["x"]).max() / np.abs(d["x"]).max())
    json.dump({"spsolve": t, "peak_mib": peak_mib(), "base_mib": base, "rel_diff": rel}, open(out_file, "w"))


def child(flag: str, infile: str, out: str) -> dict:
    """Run one measurement in a fresh interpreter; it writes its JSON result to out."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parent / "python"), os.environ.get("PYTHONPATH", "")])}
    subprocess.run([sys.executable, __file__, flag, infile, out], check=True, env=env)
    return json.load(open(out))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.0085, 0.0058, 0.0041, 0.0029, 0.0025],
                    help="mesh size on Gamma_out [cm]")
    ap.add_argument("--no-scipy", action="store_true")
    ap.add_argument("--_core", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--_scipy", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a._core:
        return run_core(*a._core)
    if a._scipy:
        return run_scipy(*a._scipy)

    import _meshes
    from eyelens import geometry

    shape = geometry.eye("average")
    rows = []
    for size in a.sizes:
        t0 = time.perf_counter()
        m = _meshes.eye_mesh(shape, size=size)
        t_mesh = time.perf_counter() - t0
        n_vert = len(np.unique(m.triangles[:, :3]))
        with tempfile.TemporaryDirectory() as td:
            mf = os.path.join(td, "mesh.npz")
            np.savez(mf, points=m.points, triangles=m.triangles, surface_edges=m.surface_edges,
                     axis_nodes=m.axis_nodes, bottom_nodes=m.bottom_nodes)
            core_out = os.path.join(td, "core.json")
            c = child("--_core", mf, core_out)
            s = None
            if not a.no_scipy:
                s = child("--_scipy", core_out + ".system.npz", os.path.join(td, "scipy.json"))
        rows.append((size, n_vert, len(m.points), t_mesh, c, s))
        print(f"size {size}: {c['n_dofs']} dofs done", file=sys.stderr)

    print(f"Average eye, nu = 0.49, load: suction profile cut at r = {R_EDGE}. "
          f"Machine load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores.\n")
    print("| size on Γ_out [cm] | vertices | nodes | dofs | mesh [s] | assembly [s] | analysis [s] | "
          "factorization [s] | solve [s] | peak RSS [MiB] (+ over import) | scipy spsolve [s] | "
          "spsolve peak [MiB] (+) | max rel. diff |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for size, nv, nn, tmesh, c, s in rows:
        sc = (f"{s['spsolve']:.3f} | {s['peak_mib']:.0f} (+{s['peak_mib'] - s['base_mib']:.0f}) | {s['rel_diff']:.1e}"
              if s else "– | – | –")
        print(f"| {size:g} | {nv} | {nn} | {c['n_dofs']} | {tmesh:.2f} | {c['assembly']:.3f} | {c['analysis']:.3f} | "
              f"{c['factorization']:.3f} | {c['solve']:.4f} | {c['peak_mib']:.0f} (+{c['peak_mib'] - c['base_mib']:.0f}) "
              f"| {sc} |")


if __name__ == "__main__":
    main()
