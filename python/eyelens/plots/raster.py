"""Fields of the eye drawn as images: the mesh is located once per figure, every field reuses it.

Filled contours of a 20k-triangle mesh cost ~0.1 s per panel to build and draw; the same field
sampled on a pixel grid and drawn with ``imshow`` costs a few milliseconds, and bilinear
resampling keeps it smooth (no contour bands); the zero level curves come from the same grid.
The sampling is linear on the four straight sub-triangles of each 6-node triangle, the
resolution of the old filled contours.
"""
from __future__ import annotations

import contourpy
import numpy as np
from matplotlib.collections import PathCollection
from matplotlib.path import Path

from .style import colour_key, symmetric_limit

PIXELS = 280  # samples across r, about the width of a field panel in pixels at 100 dpi


def sub_triangles(triangles) -> np.ndarray:
    """The 4 straight sub-triangles of each 6-node triangle (corner, corner, corner, mid order)."""
    t = np.asarray(triangles)
    return np.concatenate([t[:, [0, 3, 5]], t[:, [3, 1, 4]], t[:, [5, 4, 2]], t[:, [3, 4, 5]]])


class Raster:
    """A pixel grid over the eye, each pixel inside the mesh tied to 3 nodes and weights.

    Parameters
    ----------
    points : (n, 2) node coordinates (r, z) [cm].
    triangles : (m, 6) node indices of the 6-node triangles.
    pixels : samples across r; the z samples follow at the same spacing.
    """

    def __init__(self, points, triangles, pixels: int = PIXELS):
        p = np.asarray(points, dtype=float)
        sub = sub_triangles(triangles)
        (r0, z0), (r1, z1) = p.min(axis=0), p.max(axis=0)
        step = (r1 - r0) / pixels
        nz = max(int(round((z1 - z0) / step)), 1)
        self.shape = (nz, pixels)
        self.extent = (r0, r1, z0, z1)
        tri, w = _locate(p, sub, (r0, z0), (step, (z1 - z0) / nz), self.shape)
        self.inside = tri >= 0
        self.nodes, self.weights = sub[tri[self.inside]], w[self.inside]

    @classmethod
    def of(cls, fields: dict) -> "Raster":
        return cls(fields["points"], fields["triangles"])

    def sample(self, values) -> np.ma.MaskedArray:
        """The nodal ``values`` on the grid (rows: z upward), masked outside the eye."""
        out = np.zeros(self.shape)
        out[self.inside] = np.einsum("ij,ij->i", np.asarray(values, dtype=float)[self.nodes], self.weights)
        return np.ma.masked_array(out, mask=~self.inside)

    def draw(self, ax, values, label, *, signed=True, cmap=None, scale=1.0):
        """One field: image, zero level curve when it changes sign, its own colour bar ``label``
        from -max|v| to max|v| (``signed``) or from 0 to max v. ``scale`` converts the values to
        the unit of the label."""
        v = np.asarray(values, dtype=float) * scale
        img = self.sample(v)
        lim = symmetric_limit(v)  # of the nodes: a peak between pixel centres keeps its colour
        lo, hi = (-lim, lim) if signed else (0.0, lim)
        im = ax.imshow(img, origin="lower", extent=self.extent, cmap=cmap or ("RdBu_r" if signed else "viridis"),
                       vmin=lo, vmax=hi, interpolation="bilinear", aspect="equal")
        if signed and img.min() < 0 < img.max():
            ax.add_collection(PathCollection(self.zero_lines(img), facecolors="none", edgecolors="k",
                                             linewidths=0.7, gid="zero"), autolim=False)
        colour_key(ax, im, label)
        return im

    def zero_lines(self, img) -> list[Path]:
        """The level curves 0 of the grid values ``img``, paths in (r, z), by contourpy,
        the generator ``Axes.contour`` calls (its default algorithm and corner mask: the same lines,
        without the ~7 ms of building a ContourSet per panel, bench/results/figure_speed.md)."""
        r0, r1, z0, z1 = self.extent
        rr = np.linspace(r0, r1, self.shape[1] + 1)[:-1] + 0.5 * (r1 - r0) / self.shape[1]
        zz = np.linspace(z0, z1, self.shape[0] + 1)[:-1] + 0.5 * (z1 - z0) / self.shape[0]
        gen = contourpy.contour_generator(rr, zz, img, name="mpl2014", corner_mask=True,
                                          line_type=contourpy.LineType.SeparateCode)
        return [Path(points, codes) for points, codes in zip(*gen.lines(0.0))]


def _locate(p, sub, origin, step, shape):
    """The sub-triangle of every pixel centre (-1 outside the mesh) and its weights in it.

    Each triangle tests the pixel centres of its bounding box (a few per triangle: the mesh is
    finest where the pixels are too), all at once; a centre on a shared edge keeps one triangle.
    Faster than a trapezoid-map search (its setup alone is ~0.15 s for 20k triangles).
    """
    nz, nr = shape
    c = p[sub]  # (m, 3, 2)
    lo = np.ceil((c.min(axis=1) - origin) / step - 0.5).astype(int).clip(0, [nr - 1, nz - 1])
    hi = np.floor((c.max(axis=1) - origin) / step - 0.5).astype(int).clip(-1, [nr - 1, nz - 1])
    n = (hi - lo + 1).clip(0)
    count = n[:, 0] * n[:, 1]
    t = np.repeat(np.arange(len(sub)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)  # index inside the box
    ir = lo[t, 0] + k % n[t, 0]
    iz = lo[t, 1] + k // n[t, 0]
    x, y = origin[0] + step[0] * (ir + 0.5), origin[1] + step[1] * (iz + 0.5)
    w = _barycentric(c[t], x, y)
    ok = (w >= -1e-12).all(axis=1)  # inside or on an edge, to rounding
    pix = iz[ok] * nr + ir[ok]
    tri = np.full(shape, -1)
    weights = np.zeros(shape + (3,))
    tri.flat[pix] = t[ok]  # a centre found twice keeps the last triangle: same values on an edge
    weights.reshape(-1, 3)[pix] = w[ok]
    return tri, weights


def _barycentric(corners, x, y) -> np.ndarray:
    """Weights of the points (x, y) in the triangles ``corners`` (k, 3, 2)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    wb = ((x - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (y - a[:, 1])) / det
    wc = ((b[:, 0] - a[:, 0]) * (y - a[:, 1]) - (x - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    return np.column_stack([1.0 - wb - wc, wb, wc])
