"""The peer's own evaluation of h(r), g(r) and tau(r), from eyelens's shape parameters.

Only the *parameters* come from ``eyelens.geometry`` (so both pipelines see the same
geometry); the evaluation is re-written here in plain Python so that the peer shares no
solver code with eyelens. Scalar functions (``math``) serve the lens right-hand side, which
calls them a few thousand times per shot; ``*_vec`` variants serve meshes and outputs.
Lengths in cm; tau in cm (converted from micrometres once, in :func:`thickness`).
"""
from __future__ import annotations

import math

import numpy as np

UM = 1e-4  # micrometre in cm


class Surface:
    """Ocular surface h: corneal ellipse, limbus polynomial, scleral circle (Appendix B)."""

    def __init__(self, eye_shape):
        self.b_c = eye_shape.b_c
        self.k = eye_shape.b_c**2 / eye_shape.a_c**2
        self.r_c, self.r_s = eye_shape.r_cornea, eye_shape.r_sclera
        self.l = eye_shape.limbus_coefficients
        self.z_s, self.R_s, self.R_eye = eye_shape.z_s, eye_shape.R_s, eye_shape.R_eye

    def jet(self, r: float) -> tuple[float, float, float]:
        """(h, h', h'') at r."""
        if r < self.r_c:
            q = self.b_c**2 - self.k * r * r
            sq = math.sqrt(q)
            return (-self.b_c + sq, -self.k * r / sq, -self.k / sq - self.k**2 * r * r / (q * sq))
        if r <= self.r_s:
            return self._limbus(r)
        s = math.sqrt(max(self.R_s**2 - r * r, 0.0))
        if s == 0.0:
            return self.z_s, -math.inf, -math.inf
        return self.z_s + s, -r / s, -self.R_s**2 / s**3

    def _limbus(self, r):
        l1, l2, l3, l4, l5, l6 = self.l
        a, b = r - self.r_s, r - self.r_c  # (r - 0.7), (r - 0.5)
        # h = a^3 P(b) + b^3 Q(a) with P = l1 + l2 b + l3 b^2, Q = l4 + l5 a + l6 a^2
        P, P1, P2 = l1 + l2 * b + l3 * b * b, l2 + 2 * l3 * b, 2 * l3
        Q, Q1, Q2 = l4 + l5 * a + l6 * a * a, l5 + 2 * l6 * a, 2 * l6
        h = a**3 * P + b**3 * Q
        h1 = 3 * a * a * P + a**3 * P1 + 3 * b * b * Q + b**3 * Q1
        h2 = (6 * a * P + 6 * a * a * P1 + a**3 * P2) + (6 * b * Q + 6 * b * b * Q1 + b**3 * Q2)
        return h, h1, h2

    def h(self, r: float) -> float:
        return self.jet(r)[0]

    def h_vec(self, r) -> np.ndarray:
        return np.array([self.jet(float(x))[0] for x in np.ravel(r)])

    def dh_vec(self, r) -> np.ndarray:
        return np.array([self.jet(float(x))[1] for x in np.ravel(r)])


class Posterior:
    """Lens posterior g(r) = -b + b sqrt(1 - r^2/(K b)) (Appendix A)."""

    def __init__(self, lens_shape):
        self.K, self.b, self.R_lens = lens_shape.K, lens_shape.b, lens_shape.R_lens

    def dg(self, r: float) -> float:
        return -(r / self.K) / math.sqrt(1.0 - r * r / (self.K * self.b))

    def g(self, r: float) -> float:
        return -self.b + self.b * math.sqrt(1.0 - r * r / (self.K * self.b))


class Thickness:
    """tau(r) in cm with tau'/tau and the series coefficient t2 = (tau'/tau)'(0)."""

    def __init__(self, thickness):
        if thickness.kind == "constant":
            self.kind, self.tau0 = "constant", thickness.tau_um * UM
        elif thickness.kind == "paper":
            self.kind = "paper"
            tc, ti, ri, ci, tm, rm, cm = thickness.params
            self.tc, self.ti, self.tm = tc * UM, ti * UM, tm * UM
            self.ri, self.ci, self.rm, self.cm = ri, ci, rm, cm
            g1_at_max = math.exp(-((rm - ri) ** 2) / (2 * ci * ci))
            self.a2 = self.tm - self.ti * g1_at_max - self.tc
        else:
            raise ValueError(f"peer: thickness profile {thickness.kind!r} is not supported "
                             "(constant or paper only)")

    def jet(self, r: float) -> tuple[float, float, float]:
        """(tau, tau', tau'') at r [cm, -, 1/cm]."""
        if self.kind == "constant":
            return self.tau0, 0.0, 0.0
        v, d1, d2 = self.tc, 0.0, 0.0
        for amp, c, w in ((self.ti, self.ri, self.ci), (self.a2, self.rm, self.cm)):
            x = (r - c) / (w * w)
            G = amp * math.exp(-((r - c) ** 2) / (2 * w * w))
            v, d1, d2 = v + G, d1 - x * G, d2 + (x * x - 1.0 / (w * w)) * G
        return v, d1, d2

    def log_slope(self, r: float) -> float:
        v, d1, _ = self.jet(r)
        return d1 / v

    def t2(self) -> float:
        """(tau'/tau)'(0) = tau''(0)/tau(0) - (tau'(0)/tau(0))^2."""
        v, d1, d2 = self.jet(0.0)
        return d2 / v - (d1 / v) ** 2
