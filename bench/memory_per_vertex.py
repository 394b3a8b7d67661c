"""Peak memory of one solve per mesh vertex: the constant behind eyelens.meshing.BYTES_PER_VERTEX.

Run:  PYTHONPATH=python python bench/memory_per_vertex.py [--sizes 0.0026 0.0004 0.0002]
Each case runs in a fresh interpreter, which imports eyelens, reads its peak resident set
(VmHWM of /proc/self/status: unlike ru_maxrss it starts afresh at exec, where ru_maxrss keeps
the parent's resident set at the fork), then meshes (gmsh), assembles the P2 eye, factorizes it
(CHOLMOD), runs the coupling and recovers the stresses and the strip (pipeline.solve), and
reads the peak again. The table gives the difference per vertex, for the whole solve and for
gmsh alone (mesh_eye in another fresh interpreter).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, sys
import eyelens.pipeline as pl
from eyelens.meshing import mesh_eye
from eyelens.scene import Scene
def kb():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
flat, what = json.loads(sys.argv[1]), sys.argv[2]
scene = Scene({}, **flat)
scene.eye_shape(); mesh_eye(scene.eye_shape(), 0.05)  # gmsh and the core loaded, outside the peak
base = kb()
if what == "mesh":
    n = mesh_eye(scene.eye_shape(), scene["mesh.size"], surface_size=scene["mesh.surface_size"],
                 interior_size=scene["mesh.interior_size"], growth=scene["mesh.growth"]).n_vertices
else:
    n = pl.solve(scene).summary["n_vertices"]
print(json.dumps({"vertices": n, "base_kb": base, "peak_kb": kb()}))
"""


def measure(flat: dict, what: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(flat), what], check=True,
                         capture_output=True, text=True).stdout
    d = json.loads(out.splitlines()[-1])
    d["bytes_per_vertex"] = (d["peak_kb"] - d["base_kb"]) * 1024 / d["vertices"]
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.0026, 0.0004, 0.0002])
    ap.add_argument("--growth", type=float, default=1.25)
    args = ap.parse_args()
    print(f"mesh.growth = {args.growth}, accuracy = balanced otherwise\n")
    print("| mesh.size [cm] | vertices | solve: peak - base [MB] | solve [B/vertex] | gmsh only [B/vertex] |")
    print("|---|---|---|---|---|")
    for size in args.sizes:
        flat = {"mesh.size": size, "mesh.growth": args.growth}
        s, m = measure(flat, "solve"), measure(flat, "mesh")
        print(f"| {size:g} | {s['vertices']} | {(s['peak_kb'] - s['base_kb']) / 1024:.0f} | "
              f"{s['bytes_per_vertex']:.0f} | {m['bytes_per_vertex']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
