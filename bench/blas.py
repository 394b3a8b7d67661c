"""CHOLMOD's numeric factorization, and the whole cold solve, with Debian's reference BLAS and with
OpenBLAS (1 and 2 threads), side by side in one run.

CHOLMOD's supernodal factorization calls dgemm/dsyrk/dtrsm (BLAS) and dpotrf (LAPACK) through
libblas.so.3/liblapack.so.3; which library those names load is chosen per child process with
LD_LIBRARY_PATH (Debian's alternatives directories), the thread count with OPENBLAS_NUM_THREADS or,
in one configuration, at run time with threadpoolctl (what :mod:`eyelens.pool` does in a sweep
worker). Each child records the library it actually mapped and the thread count OpenBLAS reports.

The configurations run interleaved (repeat → mesh size → configuration), each in a fresh
process; every child factorizes its matrix ``--factorizations`` times (the first after the
ordering analysis). Min and median over all of them are printed as a Markdown table.
Usage: ``PYTHONPATH=python python bench/blas.py [--sizes ...] [--repeats 3] [--solve-sizes ...]``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

import numpy as np

HERE = Path(__file__).resolve().parent
LIB = "/usr/lib/x86_64-linux-gnu"
CONFIGS = {  # label: (LD_LIBRARY_PATH, extra environment, threadpoolctl limit in the child)
    "reference": (f"{LIB}/blas:{LIB}/lapack", {}, None),
    "OpenBLAS 1 thread": (f"{LIB}/openblas-pthread", {"OPENBLAS_NUM_THREADS": "1"}, None),
    "OpenBLAS 2 threads": (f"{LIB}/openblas-pthread", {"OPENBLAS_NUM_THREADS": "2"}, None),
    "OpenBLAS, threadpoolctl 1": (f"{LIB}/openblas-pthread", {}, 1),
}


def _blas_mapped() -> str:
    """The file that libblas.so.3 resolved to in this process."""
    for line in open("/proc/self/maps"):
        if "libblas" in line or "libopenblas" in line:
            return line.split()[-1]
    return "?"


def _openblas_threads() -> int | None:
    from threadpoolctl import threadpool_info

    n = [d["num_threads"] for d in threadpool_info() if d["internal_api"] == "openblas"
         and ".libs/" not in d["filepath"]]  # not numpy's own (numpy.libs/)
    return n[0] if n else None


def child_factorize(mesh_file: str, n: int, limit: int | None) -> dict:
    from threadpoolctl import threadpool_limits

    from eyelens.eye import Eye

    if limit:
        threadpool_limits(limit)
    d = np.load(mesh_file)
    mesh = type("Mesh", (), {k: d[k] for k in d.files})
    eye = Eye(mesh, nu=0.49, E=1.0)
    eye.solve(np.zeros(2 * eye.n_nodes))  # analysis + the first numeric factorization
    times = [eye.timings["factorization"]]
    field = np.ones(eye.quadrature_points.shape[0])
    for _ in range(n - 1):
        eye.solver.set_modulus_field(field)  # numeric factorization again, same pattern
        times.append(eye.timings["factorization"])
    return {"dofs": eye.n_dofs, "factorization": times, "analysis": eye.timings["analysis"],
            "blas": _blas_mapped(), "threads": _openblas_threads()}


def child_solve(size: float, limit: int | None) -> dict:
    from threadpoolctl import threadpool_limits

    import eyelens

    if limit:
        threadpool_limits(limit)
    t0 = time.perf_counter()
    r = eyelens.solve({"mesh": {"size": size}})
    wall = time.perf_counter() - t0
    return {"solve": wall, "p0": r["p0"], "blas": _blas_mapped(), "threads": _openblas_threads()}


def run_child(label: str, args: list[str]) -> dict:
    ld, extra, limit = CONFIGS[label]
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    env.update(extra, LD_LIBRARY_PATH=ld,
               PYTHONPATH=os.pathsep.join([str(HERE.parent / "python"), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, __file__, "--_child", json.dumps([args, limit])], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.0026, 0.0008, 0.00043],
                    help="mesh.size [cm] (≈ 21k, 89k, 217k dofs)")
    ap.add_argument("--solve-sizes", type=float, nargs="*", default=[0.0026, 0.0008],
                    help="mesh.size of the whole cold solves")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--factorizations", type=int, default=3)
    ap.add_argument("--_child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a._child:
        args, limit = json.loads(a._child)
        r = child_factorize(args[1], int(args[2]), limit) if args[0] == "factorize" else child_solve(float(args[1]), limit)
        print(json.dumps(r))
        return

    from eyelens import pipeline

    fact: dict = {}
    solves: dict = {}
    with tempfile.TemporaryDirectory() as td:
        files = {}
        for s in a.sizes:
            m = pipeline.mesh_for({"mesh": {"size": s}})
            files[s] = os.path.join(td, f"{s}.npz")
            np.savez(files[s], **{k: getattr(m, k) for k in ("points", "triangles", "surface_edges",
                                                             "axis_nodes", "bottom_nodes")})
        for rep in range(a.repeats):
            for s in a.sizes:
                for label in CONFIGS:
                    r = run_child(label, ["factorize", files[s], str(a.factorizations)])
                    fact.setdefault((s, label), []).append(r)
            for s in a.solve_sizes:
                for label in CONFIGS:
                    solves.setdefault((s, label), []).append(run_child(label, ["solve", str(s)]))
            print(f"repeat {rep + 1}/{a.repeats} done", file=sys.stderr)
    report(a, fact, solves)


def _stats(xs) -> str:
    return f"{min(xs):.3f} / {median(xs):.3f}"


def report(a, fact, solves):
    labels = list(CONFIGS)
    print(f"{a.repeats} repeats, {a.factorizations} factorizations per child; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the end.\n")
    print("Numeric factorization [s], min / median:\n")
    print("| mesh.size [cm] | dofs | " + " | ".join(labels) + " | OpenBLAS 1 / 2 threads vs reference (medians) |")
    print("|---:|---:|" + "---:|" * len(labels) + "---|")
    for s in a.sizes:
        rs = {lb: fact[(s, lb)] for lb in labels}
        med = {lb: median(t for r in rs[lb] for t in r["factorization"]) for lb in labels}
        cells = [_stats([t for r in rs[lb] for t in r["factorization"]]) for lb in labels]
        ratio = f"{med['reference'] / med['OpenBLAS 1 thread']:.2f}× / {med['reference'] / med['OpenBLAS 2 threads']:.2f}×"
        print(f"| {s:g} | {rs['reference'][0]['dofs']:,} | " + " | ".join(cells) + f" | {ratio} faster |")
    if solves:
        print("\nWhole cold `eyelens.solve` in a fresh process (mesh, assembly, analysis, factorization, "
              "coupling, outputs; imports excluded) [s], min / median:\n")
        print("| mesh.size [cm] | " + " | ".join(labels) + " |")
        print("|---:|" + "---:|" * len(labels))
        for s in a.solve_sizes:
            print(f"| {s:g} | " + " | ".join(_stats([r["solve"] for r in solves[(s, lb)]]) for lb in labels) + " |")
    print("\nWhat each child loaded (libblas.so.3 → file; OpenBLAS threads as threadpoolctl reports them):\n")
    for lb in labels:
        r = fact[(a.sizes[0], lb)][0]
        print(f"* {lb}: `{r['blas']}`, threads {r['threads']}")


if __name__ == "__main__":
    main()
