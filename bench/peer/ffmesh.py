"""Meshes in FreeFem's ``.msh`` format: from an eyelens mesh, or FreeFem-native for development.

The ``.msh`` file lists the vertices (x y label), the triangles (three 1-based vertex numbers and
a region) and the boundary edges (two vertex numbers and a label). Labels: 1 axis r = 0,
2 bottom z = h(R_eye), 3 ocular surface. FreeFem builds its own P2 nodes from the vertices, at
the midpoints of straight edges: on the surface they sit on the chords, slightly inside the
curved Gamma_out where eyelens's curved P2 nodes lie.
"""
from __future__ import annotations

import math
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

AXIS, BOTTOM, SURFACE = 1, 2, 3
HERE = Path(__file__).resolve().parent


@dataclass
class FFMesh:
    points: np.ndarray      # (nv, 2) vertices (r, z) [cm]
    triangles: np.ndarray   # (nt, 3) 0-based, counter-clockwise
    edges: np.ndarray       # (nbe, 2) 0-based boundary edges
    edge_labels: np.ndarray  # (nbe,)
    source: str = "file"     # "eyelens", "freefem" (dev fallback) or "file"

    @property
    def n_vertices(self) -> int:
        return len(self.points)

    def surface_vertices(self) -> np.ndarray:
        """Vertex indices on Gamma_out, sorted by r."""
        idx = np.unique(self.edges[self.edge_labels == SURFACE])
        return idx[np.argsort(self.points[idx, 0])]


def from_triangulation(points, triangles, z_bottom: float, tol: float = 1e-9,
                       source: str = "eyelens") -> FFMesh:
    """Corner vertices of a (P1 or P2) triangulation, compacted, oriented, with labelled edges.

    ``triangles`` may have 6 columns (P2); only the first three (the corners) are kept.
    """
    tri = np.asarray(triangles)[:, :3].astype(np.int64)
    used = np.unique(tri)
    renum = -np.ones(len(points), dtype=np.int64)
    renum[used] = np.arange(len(used))
    pts = np.asarray(points, dtype=float)[used, :2]
    tri = renum[tri]
    a, b, c = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    if np.any(area2 == 0):
        raise ValueError("mesh has degenerate triangles")
    flip = area2 < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    # boundary edges: those that belong to exactly one triangle, kept in the triangle's direction
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(e, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    edges = e[count[inv.ravel()] == 1]
    p0, p1 = pts[edges[:, 0]], pts[edges[:, 1]]
    labels = np.full(len(edges), SURFACE)
    labels[(np.abs(p0[:, 1] - z_bottom) < tol) & (np.abs(p1[:, 1] - z_bottom) < tol)] = BOTTOM
    labels[(np.abs(p0[:, 0]) < tol) & (np.abs(p1[:, 0]) < tol)] = AXIS
    return FFMesh(pts, tri, edges, labels, source)


def write_msh(mesh: FFMesh, path) -> Path:
    path = Path(path)
    vlab = np.zeros(mesh.n_vertices, dtype=int)
    for lab in (SURFACE, BOTTOM, AXIS):  # a corner gets the smallest label of its edges
        vlab[mesh.edges[mesh.edge_labels == lab].ravel()] = lab
    with open(path, "w") as f:
        f.write(f"{mesh.n_vertices} {len(mesh.triangles)} {len(mesh.edges)}\n")
        for (x, y), lab in zip(mesh.points, vlab):
            f.write(f"{x:.17g} {y:.17g} {lab}\n")
        for t in mesh.triangles + 1:
            f.write(f"{t[0]} {t[1]} {t[2]} 0\n")
        for ed, lab in zip(mesh.edges + 1, mesh.edge_labels):
            f.write(f"{ed[0]} {ed[1]} {lab}\n")
    return path


def read_msh(path) -> FFMesh:
    tok = Path(path).read_text().split()
    nv, nt, nbe = (int(x) for x in tok[:3])
    a = np.array(tok[3:3 + 3 * nv], dtype=float).reshape(nv, 3)
    o = 3 + 3 * nv
    t = np.array(tok[o:o + 4 * nt], dtype=np.int64).reshape(nt, 4)
    o += 4 * nt
    b = np.array(tok[o:o + 3 * nbe], dtype=np.int64).reshape(nbe, 3)
    return FFMesh(a[:, :2], t[:, :3] - 1, b[:, :2] - 1, b[:, 2])


# -- development fallback: a FreeFem-native mesh of the same geometry ----------------------
def _surface_polyline(surface, n_dense=20000):
    """Dense points of Gamma_out from (0, h(0)) to (R_eye, h(R_eye)), parametrized so that the
    vertical end of the sclera is resolved (by angle about the scleral centre)."""
    r_switch = min(0.9, 0.75 * surface.R_eye)
    r1 = np.linspace(0.0, r_switch, n_dense)
    z1 = surface.h_vec(r1)
    phi0 = math.atan2(surface.h(r_switch) - surface.z_s, r_switch)
    phi_end = math.atan2(surface.h(surface.R_eye) - surface.z_s, surface.R_eye)
    phi = np.linspace(phi0, phi_end, n_dense // 4)[1:]
    # Points on the circle; the circle may be cut by R_eye < R_s (flat sclera): clip to R_eye.
    r2 = np.minimum(surface.R_s * np.cos(phi), surface.R_eye)
    z2 = surface.z_s + surface.R_s * np.sin(phi)
    return np.concatenate([r1, r2]), np.concatenate([z1, z2])


def dev_polygon(surface, size=0.004, lens_zone=0.8, outer_size=0.03, inner_size=0.06):
    """Counter-clockwise boundary polygon: bottom (label 2), surface (3), axis (1).

    Surface spacing ``size`` for r <= lens_zone, growing linearly to ``outer_size`` at R_eye;
    the axis and the bottom grow from the surface spacing to ``inner_size``.
    """
    r, z = _surface_polyline(surface)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(z)))])
    frac = np.clip((r - lens_zone) / (surface.R_eye - lens_zone), 0.0, 1.0)
    spacing = size + (outer_size - size) * frac
    # node count coordinate: integral of ds / spacing, sampled at integers
    m = np.concatenate([[0.0], np.cumsum(np.diff(s) * 2.0 / (spacing[1:] + spacing[:-1]))])
    n = max(int(round(m[-1])), 4)
    target = np.linspace(0.0, m[-1], n + 1)
    rs, zs = np.interp(target, m, r), np.interp(target, m, z)
    # back onto the curve: by r on the graph part, by angle on the steep scleral part
    steep = rs > min(0.9, 0.75 * surface.R_eye)
    phi = np.arctan2(zs[steep] - surface.z_s, rs[steep])
    rs[steep] = np.minimum(surface.R_s * np.cos(phi), surface.R_eye)
    zs[steep] = surface.z_s + surface.R_s * np.sin(phi)
    zs[~steep] = surface.h_vec(rs[~steep])
    rs[0], zs[0] = 0.0, surface.h(0.0)
    rs[-1], zs[-1] = surface.R_eye, surface.h(surface.R_eye)
    z_b = zs[-1]
    bottom = _graded(0.0, surface.R_eye, inner_size, outer_size)   # from the axis to R_eye
    axis = _graded(z_b, zs[0], inner_size, size)                   # from the bottom up
    pts, labs = [], []
    for x in bottom[:-1]:
        pts.append((x, z_b)); labs.append(BOTTOM)
    for x, y in zip(rs[::-1][:-1], zs[::-1][:-1]):
        pts.append((x, y)); labs.append(SURFACE)
    for y in axis[::-1][:-1]:
        pts.append((0.0, y)); labs.append(AXIS)
    return np.array(pts), np.array(labs)


def _graded(a, b, h_a, h_b):
    """Points from a to b with spacing varying linearly from h_a to h_b."""
    L = abs(b - a)
    x = np.linspace(0.0, 1.0, 2001)
    h = h_a + (h_b - h_a) * x
    m = np.concatenate([[0.0], np.cumsum(np.diff(x) * L * 2.0 / (h[1:] + h[:-1]))])
    n = max(int(round(m[-1])), 1)
    t = np.interp(np.linspace(0.0, m[-1], n + 1), m, x)
    return a + (b - a) * t


def dev_mesh(surface, workdir, size=0.004, lens_zone=0.8, freefem="FreeFem++") -> FFMesh:
    """FreeFem-native mesh (``buildmesh``) of the polygon of :func:`dev_polygon`."""
    workdir = Path(workdir)
    pts, labs = dev_polygon(surface, size=size, lens_zone=lens_zone)
    poly = workdir / "poly.txt"
    with open(poly, "w") as f:
        f.write(f"{len(pts)}\n")
        for (x, y), lab in zip(pts, labs):
            f.write(f"{x:.17g} {y:.17g} {lab}\n")
    out = workdir / "eye_dev.msh"
    subprocess.run([freefem, "-nw", "-v", "0", str(HERE / "mesh_dev.edp"), "-poly", str(poly),
                    "-out", str(out)], check=True, capture_output=True, text=True)
    m = read_msh(out)
    # buildmesh keeps the polygon vertices; re-derive the labels from the geometry so that
    # both mesh sources go through the same code.
    return from_triangulation(m.points, m.triangles, z_bottom=surface.h(surface.R_eye),
                              source="freefem")
