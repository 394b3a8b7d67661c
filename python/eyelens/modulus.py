"""The paper's spatially dependent Young's modulus E_eye(r, z) (Appendix, docs/derivations.md D12).

Points are described by polar coordinates about the scleral centre X_cent = (0, z_s):
rho = |X - X_cent| and phi = atan2(z - z_s, r) (pi/2 on the axis). Three regions:

* centre (vitreous), rho < d_cent = R_eye - d_mid - d_choroid: E = E_cent;
* outer layer, rho >= rho_mid(phi), where Gamma_mid is Gamma_out offset inward by d_mid along
  its normal: E = E_out(phi), E_cornea above phi_0.5, E_sclera below phi_0.7, linear in phi
  between them (the printed inequality is reversed, docs/derivations.md D12);
* middle, d_cent <= rho < rho_mid(phi): linear in rho from E_cent to E_out(phi).

Only defined for eyes whose sclera is centred where the domain ends (R_s == R_eye): otherwise
X_cent lies outside Omega and d_cent has no meaning. Moduli in MPa, lengths in cm.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError, check_range
from .geometry import EyeShape

_N_TABLE = 20001  # samples of Gamma_out on [0, r_sclera]; linear interpolation error ~1e-9 cm


class HeterogeneousModulus:
    """E_eye(r, z) [MPa] of the paper's heterogeneous eye.

    Parameters
    ----------
    eye : EyeShape
        Must have ``R_s == R_eye`` (the average-sclera family).
    E_cornea : float
        Outer-layer modulus of the cornea [MPa].
    E_sclera_ratio : float
        E_sclera / E_cornea.
    E_cent : float
        Modulus of the centre (vitreous) region [MPa].
    d_mid : float
        Thickness of the outer layer, measured along the normal of Gamma_out [cm].
    d_choroid : float
        Thickness of the choroid and retina at r = R_eye [cm]; d_cent = R_eye - d_mid - d_choroid.
    """

    def __init__(self, eye: EyeShape, E_cornea: float = 0.2, E_sclera_ratio: float = 5.0,
                 E_cent: float = 1.17e-6, d_mid: float = 0.05, d_choroid: float = 0.06):
        if not isinstance(eye, EyeShape):
            raise ParameterError(f"eye: expected an EyeShape, got {type(eye).__name__}")
        if not math.isclose(eye.R_s, eye.R_eye, rel_tol=1e-12):
            raise ParameterError(
                f"E_eye = heterogeneous: defined only for eyes with eye.R_s = eye.R_eye (the "
                f"sclera centred at the bottom of the domain); got eye.R_s = {eye.R_s}, "
                f"eye.R_eye = {eye.R_eye} (docs/derivations.md D12)")
        self.eye = eye
        self.E_cornea = check_range("eye.heterogeneous.E_cornea", E_cornea, 0.0, 1e4, lo_open=True)
        ratio = check_range("eye.heterogeneous.sclera_ratio", E_sclera_ratio, 0.0, 1e4, lo_open=True)
        self.E_sclera = ratio * self.E_cornea
        self.E_cent = check_range("eye.heterogeneous.E_cent", E_cent, 0.0, 1e4, lo_open=True)
        self.d_mid = check_range("eye.heterogeneous.d_mid", d_mid, 0.0, 0.5, lo_open=True)
        self.d_choroid = check_range("eye.heterogeneous.d_choroid", d_choroid, 0.0, 0.5)
        self.z_s = eye.z_s
        self.d_cent = eye.R_eye - self.d_mid - self.d_choroid
        self.phi_05 = self._surface_angle(eye.r_cornea)
        self.phi_07 = self._surface_angle(eye.r_sclera)
        self._tabulate()

    # -- construction ------------------------------------------------------------------------
    def _surface_angle(self, r: float) -> float:
        return math.atan2(float(self.eye.h(r)) - self.z_s, r)

    def _tabulate(self):
        """(phi, rho) along Gamma_out and Gamma_mid on [0, r_sclera], phi increasing.

        On the sclera both curves are circles about X_cent (the normals are radial there), so
        they need no table: rho_out = R_s and rho_mid = R_s - d_mid for phi < phi_0.7.
        """
        r = np.linspace(0.0, self.eye.r_sclera, _N_TABLE)
        h, h1, _ = self.eye.eval(r)
        w = np.sqrt(1.0 + h1 * h1)
        nr, nz = -h1 / w, 1.0 / w
        rm, zm = r - self.d_mid * nr, h - self.d_mid * nz
        phi_o, rho_o = np.arctan2(h - self.z_s, r), np.hypot(r, h - self.z_s)
        phi_m, rho_m = np.arctan2(zm - self.z_s, rm), np.hypot(rm, zm - self.z_s)
        # The inward offset folds where d_mid exceeds the radius of curvature of a convex part
        # of Gamma_out (0.340 cm at r = 0.666 for the average eye); rays then cross it more
        # than once and rho_mid(phi) is not defined.
        if np.any(np.diff(phi_m) >= 0) or np.any(rm < -1e-12):
            raise ParameterError(
                f"eye.heterogeneous.d_mid = {self.d_mid}: the inward offset of the ocular surface "
                "by d_mid folds over itself (d_mid exceeds a radius of curvature of the surface)")
        self._phi_out, self._rho_out = phi_o[::-1], rho_o[::-1]
        self._phi_mid, self._rho_mid = phi_m[::-1], rho_m[::-1]
        self._phi_mid[-1] = math.pi / 2  # the apex offset lies on the axis exactly
        if not self.d_cent < float(np.min(self._rho_mid)) - 1e-9 or self.d_cent <= 0:
            raise ParameterError(
                f"eye.heterogeneous.d_choroid = {self.d_choroid}: the centre region (radius "
                f"d_cent = R_eye - d_mid - d_choroid = {self.d_cent:.6g} cm) must lie inside the "
                f"outer layer (min rho_mid = {np.min(self._rho_mid):.6g} cm) and have a positive radius")

    # -- the field ---------------------------------------------------------------------------
    def polar(self, r, z):
        """(rho, phi) about X_cent; phi in [0, pi/2]."""
        r, z = self._check_points(r, z)
        dz = z - self.z_s
        return np.hypot(r, dz), np.clip(np.arctan2(dz, r), 0.0, math.pi / 2)

    def rho_out(self, phi):
        """Distance from X_cent to Gamma_out along the ray at angle phi [cm]."""
        return self._along(phi, self._phi_out, self._rho_out, self.eye.R_s)

    def rho_mid(self, phi):
        """Distance from X_cent to Gamma_mid along the ray at angle phi [cm]."""
        return self._along(phi, self._phi_mid, self._rho_mid, self.eye.R_s - self.d_mid)

    @staticmethod
    def _along(phi, table_phi, table_rho, sclera_rho):
        phi = np.asarray(phi, dtype=float)
        return np.where(phi < table_phi[0], sclera_rho, np.interp(phi, table_phi, table_rho))

    def E_out(self, phi):
        """Outer-layer modulus [MPa]: cornea, linear limbus in phi, sclera."""
        phi = np.asarray(phi, dtype=float)
        limbus = self.E_cornea + (self.E_cornea - self.E_sclera) / (self.phi_05 - self.phi_07) * (phi - self.phi_05)
        return np.where(phi > self.phi_05, self.E_cornea, np.where(phi < self.phi_07, self.E_sclera, limbus))

    def region(self, r, z):
        """0 in the centre, 1 in the middle region, 2 in the outer layer."""
        rho, phi = self.polar(r, z)
        return np.where(rho < self.d_cent, 0, np.where(rho < self.rho_mid(phi), 1, 2))

    def __call__(self, r, z):
        """E_eye [MPa] at points (r, z) [cm]; arrays broadcast."""
        rho, phi = self.polar(r, z)
        E_o = self.E_out(phi)
        rho_m = self.rho_mid(phi)
        E_m = self.E_cent + (E_o - self.E_cent) * (rho - self.d_cent) / (rho_m - self.d_cent)
        return np.where(rho < self.d_cent, self.E_cent, np.where(rho < rho_m, E_m, E_o))

    @staticmethod
    def _check_points(r, z):
        r, z = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(z, dtype=float))
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(z))):
            raise ParameterError("E_eye(r, z): coordinates must be finite numbers")
        if np.any(r < 0):
            raise ParameterError(f"E_eye(r, z): r = {np.min(r)} < 0 lies outside the axisymmetric domain")
        return r, z

    def __repr__(self):
        return (f"HeterogeneousModulus(E_cornea={self.E_cornea}, E_sclera={self.E_sclera}, "
                f"E_cent={self.E_cent}, d_mid={self.d_mid}, d_cent={self.d_cent})")
