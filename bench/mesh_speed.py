"""Mesh-generation time and size over the resolution range of ``eyelens.meshing.mesh_eye``.

Run:  PYTHONPATH=python python bench/mesh_speed.py [--eye average] [--max-vertices 100000]
Prints a Markdown table: the resolution parameter ``size`` (surface element size under the
lens, cm), the derived sizes, vertex/node/triangle counts, the longest edge, and the wall time
(best of ``--repeat`` runs, full call: gmsh, snapping onto h, compaction and checks).
"""
from __future__ import annotations

import argparse
import time

from eyelens.geometry import eye
from eyelens.meshing import mesh_eye

SIZES = (0.03, 0.02, 0.012, 0.008, 0.006, 0.004, 0.0025, 0.0015, 0.001, 0.0007, 0.0005,
         0.0004, 0.0003, 0.0002)


def time_mesh(e, size, repeat):
    best, m = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        m = mesh_eye(e, size)
        best = min(best, time.perf_counter() - t0)
    return m, best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eye", default="average")
    ap.add_argument("--limbus", default="c2")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--max-vertices", type=int, default=100_000,
                    help="stop after the first mesh above this count")
    args = ap.parse_args()
    e = eye(args.eye, limbus=args.limbus)
    mesh_eye(e, 0.03)  # load gmsh once, outside the timings
    print(f"eye = {args.eye} ({args.limbus}), growth 1.25, lens_zone 0.8 cm\n")
    print("| size [cm] | surface_size | interior_size | vertices | P2 nodes | triangles | max edge [cm] | time [s] |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for s in SIZES:
        m, t = time_mesh(e, s, args.repeat if s >= 0.001 else 1)
        print(f"| {s:g} | {m.meta['surface_size']:.3g} | {m.meta['interior_size']:.3g} | {m.n_vertices} | "
              f"{m.n_nodes} | {m.n_triangles} | {m.max_edge_length:.4f} | {t:.3f} |", flush=True)
        if m.n_vertices > args.max_vertices:
            break


if __name__ == "__main__":
    main()
