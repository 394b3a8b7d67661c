"""CHOLMOD simplicial against supernodal LL' on the eye's own matrices, side by side.

For each mesh size the balanced baseline's unit-modulus matrix on the free dofs (from the core,
``EyeSolver.assembled_matrix``) is written as Matrix Market, and a small C program (compiled here
against the system's CHOLMOD) times analysis + numeric factorization + 5 triangular solves with
each method, alternating which goes first, ``--repeat`` times, under each BLAS found: the default
``libblas.so.3`` (OpenBLAS where Debian's alternative points to it), OpenBLAS on one thread, and
Debian's reference BLAS. The choice in ``cpp/elasticity_solve.cpp`` (simplicial below
``EyeSolver::kSimplicialBelowDofs``) rests on these numbers.

    PYTHONPATH=python python bench/cholmod_methods.py [--sizes 0.03 0.008 ...] [--repeat 5]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
from pathlib import Path

BENCH = Path(__file__).resolve().parent
REFERENCE_BLAS = Path("/usr/lib/x86_64-linux-gnu/blas")
SIZES = (0.03, 0.02, 0.008, 0.005, 0.0035, 0.0026, 0.0013, 0.0008, 0.0005, 0.00035)

PROGRAM = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <suitesparse/cholmod.h>
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
/* The settings of Eigen's CholmodSupernodalLLT and CholmodSimplicialLLT. */
static double run(cholmod_sparse *A, int super) {
    cholmod_common c; cholmod_start(&c);
    c.print = 0;
    if (super) c.supernodal = CHOLMOD_SUPERNODAL;
    else { c.supernodal = CHOLMOD_SIMPLICIAL; c.final_asis = 0; c.final_super = 0; c.final_ll = 1; }
    double t0 = now();
    cholmod_factor *L = cholmod_analyze(A, &c);
    cholmod_factorize(A, L, &c);
    cholmod_dense *b = cholmod_ones(A->nrow, 1, CHOLMOD_REAL, &c);
    for (int i = 0; i < 5; ++i) { cholmod_dense *x = cholmod_solve(CHOLMOD_A, L, b, &c); cholmod_free_dense(&x, &c); }
    double t = now() - t0;
    if (c.status != CHOLMOD_OK) { fprintf(stderr, "CHOLMOD status %d\n", c.status); exit(1); }
    cholmod_free_dense(&b, &c); cholmod_free_factor(&L, &c); cholmod_finish(&c);
    return t;
}
int main(int argc, char **argv) {
    int reps = atoi(argv[2]);
    cholmod_common c; cholmod_start(&c);
    FILE *f = fopen(argv[1], "r");
    cholmod_sparse *A = cholmod_read_sparse(f, &c); fclose(f);
    for (int r = 0; r < reps; ++r)
        for (int s = 0; s < 2; ++s) { int super = (r + s) % 2; printf("%d %.6f\n", super, run(A, super)); }
    return 0;
}
"""


def export(size: float, folder: Path) -> tuple[int, Path]:
    import scipy.io
    import scipy.sparse as sp

    from eyelens import pipeline
    from eyelens.eye import Eye
    from eyelens.scene import default

    eye = Eye(pipeline.mesh_for({"mesh": {"size": size}}), nu=default("eye.nu"), E=1.0)
    data, indices, indptr, shape = eye.solver.assembled_matrix()
    path = folder / f"K_{shape[0]}.mtx"
    scipy.io.mmwrite(path, sp.tril(sp.csc_matrix((data, indices, indptr), shape=shape)).tocsc(),
                     symmetry="symmetric")
    return shape[0], path


def blas_configs() -> dict[str, dict]:
    out = {"default libblas.so.3": {}, "default, 1 thread": {"OPENBLAS_NUM_THREADS": "1"}}
    if (REFERENCE_BLAS / "libblas.so.3").exists():
        out["reference BLAS"] = {"LD_LIBRARY_PATH": str(REFERENCE_BLAS)}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=SIZES)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", default=str(BENCH / "results" / "cholmod_methods.md"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="eyelens-cholmod-") as d:
        d = Path(d)
        (d / "m.c").write_text(PROGRAM)
        subprocess.run(["cc", "-O2", "-o", str(d / "m"), str(d / "m.c"), "-lcholmod"], check=True)
        matrices = [export(s, d) for s in a.sizes]
        blas = os.path.realpath("/usr/lib/x86_64-linux-gnu/libblas.so.3")
        rows = [f"# CHOLMOD simplicial against supernodal LL' ({a.repeat} alternating runs each)", "",
                f"Analysis + numeric factorization + 5 solves, min / median [ms]; default libblas.so.3 = `{blas}`; "
                f"{os.cpu_count()} cores shared with other work. `PYTHONPATH=python python bench/cholmod_methods.py`.", "",
                "| BLAS | dofs | simplicial | supernodal | simplicial / supernodal (min) |", "|---|---:|---:|---:|---:|"]
        for name, env in blas_configs().items():
            for n, path in matrices:
                out = subprocess.run([str(d / "m"), str(path), str(a.repeat)], check=True, capture_output=True,
                                     text=True, env={**os.environ, **env}).stdout.split()
                t = {0: [], 1: []}
                for sup, sec in zip(out[::2], out[1::2]):
                    t[int(sup)].append(1e3 * float(sec))
                rows.append(f"| {name} | {n:,} | {min(t[0]):.1f} / {statistics.median(t[0]):.1f} | "
                            f"{min(t[1]):.1f} / {statistics.median(t[1]):.1f} | {min(t[0]) / min(t[1]):.2f} |")
    text = "\n".join(rows) + "\n"
    print(text)
    Path(a.out).write_text(text)


if __name__ == "__main__":
    main()
