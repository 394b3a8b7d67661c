"""Even least-squares cubic spline of delta = H - h (docs/derivations.md D10.2).

The data (R_i, delta_i) are mirrored to R < 0 and fitted by ``scipy.interpolate.make_lsq_spline``
with knots every ``spacing`` cm on [-x_max, x_max]; the mirrored problem has an even solution,
so delta'(0) = 0 as the lens series needs (docs/derivations.md D5.1). x_max is rounded up to a whole number
of knot intervals (0.95 -> 0.96 for 0.04 cm knots), as eyelens does. Beyond x_max the spline is
continued by its end value (the lens never gets there).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline, PPoly, make_lsq_spline


class EvenSpline:
    """delta(R) with scalar ``jet(R)`` -> (delta, delta', delta'') and ``d1(R)``."""

    def __init__(self, R, delta, spacing=0.04, x_max=0.95):
        R, delta = np.asarray(R, float), np.asarray(delta, float)
        n = math.ceil(x_max / spacing - 1e-9)
        self.x_max = n * spacing
        keep = (R >= 0) & (R <= self.x_max)
        R, delta = R[keep], delta[keep]
        order = np.argsort(R)
        R, delta = R[order], delta[order]
        # Mirror every point, R = 0 included, so each datum keeps its weight in the even fit.
        x = np.concatenate([-R[::-1], R])
        y = np.concatenate([delta[::-1], delta])
        inner = np.arange(-n + 1, n) * spacing
        t = np.concatenate([[-self.x_max] * 4, inner, [self.x_max] * 4])
        sp = make_lsq_spline(x, y, t, k=3)
        # On symmetric knots an even spline has symmetric coefficients; the LSQ solution has
        # them up to rounding, so symmetrize to make delta exactly even.
        self.bspline = BSpline(t, 0.5 * (sp.c + sp.c[::-1]), 3)
        pp = PPoly.from_spline(self.bspline)
        # Keep the pieces on [0, x_max] for a fast scalar Horner evaluation.
        first = np.searchsorted(pp.x, 0.0, side="right") - 1
        self._x = pp.x[first:]
        self._c = pp.c[:, first:].T.copy()  # rows: (c3, c2, c1, c0) in powers of (R - x_k)
        self.spacing = spacing
        self._end = self.jet(self.x_max - 1e-15)[0]

    def _piece(self, R):
        k = min(int((R - self._x[0]) / self.spacing), len(self._c) - 1)
        return self._c[k], R - self._x[k]

    def jet(self, R: float) -> tuple[float, float, float]:
        sign = -1.0 if R < 0 else 1.0
        R = abs(R)
        if R >= self.x_max:
            return getattr(self, "_end", 0.0), 0.0, 0.0
        (a, b, c, d), x = self._piece(R)
        return (((a * x + b) * x + c) * x + d, sign * ((3 * a * x + 2 * b) * x + c),
                6 * a * x + 2 * b)

    def d1(self, R: float) -> float:
        s = -1.0 if R < 0 else 1.0
        R = abs(R)
        if R >= self.x_max:
            return 0.0
        (a, b, c, _), x = self._piece(R)
        return s * ((3 * a * x + 2 * b) * x + c)
