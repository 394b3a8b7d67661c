"""Second-order triangular mesh of the ocular domain Omega: the :class:`Mesh` type, its files,
and its Jacobians and area (from the core's ``p2_jacobian_determinants``).

Omega lies under Gamma_out (z = h(r), 0 <= r <= R_eye), above Gamma_in,h (z = h(R_eye)) and to
the right of the axis Gamma_in,v (r = 0). Lengths are in cm. :func:`eyelens.meshing.mesh_eye`
builds the mesh with gmsh.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .errors import ParameterError


@dataclass(frozen=True, eq=False)
class Mesh:
    """P2 (6-node) triangle mesh of Omega in (r, z) coordinates [cm].

    Attributes
    ----------
    points : (N, 2) float
        Node coordinates [r, z]. The first ``n_vertices`` rows are the triangle corners,
        the rest are mid-edge nodes.
    triangles : (M, 6) int
        Node indices v0 v1 v2 m01 m12 m20, counter-clockwise.
    surface_edges : (K, 3) int
        Edges on Gamma_out as (v0, v1, mid), with r(v0) < r(v1), ordered by increasing r.
    axis_nodes, bottom_nodes : int arrays
        All nodes (corners and mids) on the axis r = 0 and on the bottom z = h(R_eye),
        sorted by z and by r respectively.
    n_vertices : int
        Number of corner nodes.
    meta : dict
        The eye parameters and the sizes used (JSON-serialisable).
    """

    points: np.ndarray
    triangles: np.ndarray
    surface_edges: np.ndarray
    axis_nodes: np.ndarray
    bottom_nodes: np.ndarray
    n_vertices: int
    meta: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def surface_nodes(self) -> np.ndarray:
        """All nodes on Gamma_out ordered by increasing r (corner, mid, corner, ...)."""
        e = self.surface_edges
        seq = np.column_stack([e[:, 0], e[:, 2]]).ravel()
        return np.append(seq, e[-1, 1])

    @property
    def max_edge_length(self) -> float:
        """Longest straight corner-to-corner edge [cm] (the paper's mesh-size measure)."""
        return float(np.max(_corner_edge_lengths(self.points, self.triangles)))

    def jacobian(self, xi: np.ndarray) -> np.ndarray:
        """det of the isoparametric map at reference points xi (Q, 2): array (M, Q)."""
        return _core.p2_jacobian_determinants(self.points, self.triangles, np.asarray(xi, dtype=float))

    def area(self) -> float:
        """Area of the curved mesh [cm^2]; det J is quadratic, so a degree-2 rule is exact."""
        w = np.full(3, 1.0 / 6.0)
        return float(np.sum(self.jacobian(_EDGE_MIDPOINTS) @ w))

    def to_meshio(self):
        """A ``meshio.Mesh`` with triangle6 cells (z stored as the second coordinate)."""
        import meshio

        pts = np.column_stack([self.points, np.zeros(self.n_nodes)])
        return meshio.Mesh(pts, [("triangle6", self.triangles)])

    def save(self, path) -> None:
        """Write the mesh to an NPZ file."""
        np.savez_compressed(
            path, points=self.points, triangles=self.triangles, surface_edges=self.surface_edges,
            axis_nodes=self.axis_nodes, bottom_nodes=self.bottom_nodes,
            n_vertices=np.int64(self.n_vertices), meta=np.array(json.dumps(self.meta)))

    @classmethod
    def load(cls, path) -> "Mesh":
        """Read a mesh written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as f:
                return cls(points=f["points"], triangles=f["triangles"],
                           surface_edges=f["surface_edges"], axis_nodes=f["axis_nodes"],
                           bottom_nodes=f["bottom_nodes"], n_vertices=int(f["n_vertices"]),
                           meta=json.loads(str(f["meta"])))
        except KeyError as exc:
            raise ParameterError(f"mesh file {path}: missing array {exc}") from None


# -- P2 geometry helpers -----------------------------------------------------------------------
_EDGE_MIDPOINTS = np.array([[0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])


def _corner_edge_lengths(points, triangles):
    c = points[triangles[:, :3]]
    return np.linalg.norm(c - np.roll(c, -1, axis=1), axis=2)
