"""The Maki-Ross lens in Python/scipy, as the paper's authors ran it (Eqs odeT, odeRl, p).

Shooting on Sigma = R_lens'(0): ``solve_ivp`` (DOP853) from the cubic series start at
r0 = 1e-4 cm (docs/derivations.md D5.2) and ``brentq`` on Sigma in [0.95, 1.05] for T(R_lens) = 0. The
suction pressure is evaluated with the exact formula of docs/derivations.md D7.1 (T' and R_lens' taken
from the ODE right-hand sides), with the closed-form limit 5.2 at s = 0; the paper used
centred finite differences instead, which differ by up to 3e-3 of max|p| (docs/derivations.md D7.1).
Lengths in cm (tau too), E_lens and p in MPa.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


@dataclass
class LensResult:
    s: np.ndarray          # lens reference grid [cm]
    R: np.ndarray          # deformed radius R_lens(s) [cm]
    T: np.ndarray          # scaled radial tension [cm]
    p: np.ndarray          # suction pressure [MPa]
    Sigma: float
    R_edge: float          # R_lens(R_lens_ref)
    shots: int             # ODE integrations done by the shooting
    rhs_calls: int


class Lens:
    """Lens on the surface H = h + delta; ``solve(delta)`` returns a :class:`LensResult`.

    Parameters
    ----------
    surface, posterior, thickness : :mod:`peer.shapes` objects (h, g, tau).
    E_lens : Young's modulus [MPa]. sigma : Poisson's ratio.
    grid : lens reference grid s_j, from 0 to R_lens [cm].
    rtol, atol : DOP853 tolerances (T and R are O(0.01..1) cm, so atol 1e-13 is ~1e-12 relative).
    """

    def __init__(self, surface, posterior, thickness, E_lens, sigma, grid,
                 rtol=1e-10, atol=1e-13, r0=1e-4, bracket=(0.95, 1.05)):
        self.h, self.g, self.tau = surface, posterior, thickness
        self.E, self.sigma = E_lens, sigma
        self.grid = np.asarray(grid, dtype=float)
        if self.grid[0] != 0.0 or abs(self.grid[-1] - posterior.R_lens) > 1e-12:
            raise ValueError("lens grid must run from 0 to R_lens")
        self.rtol, self.atol, self.r0, self.bracket = rtol, atol, r0, bracket
        self.calls = 0

    # -- the ODE -------------------------------------------------------------------------
    def _H_jet(self, R, delta):
        h, h1, h2 = self.h.jet(R)
        if delta is not None:
            d, d1, d2 = delta.jet(R)
            h, h1, h2 = h + d, h1 + d1, h2 + d2
        return h, h1, h2

    def _rhs_factory(self, delta):
        sig = self.sigma
        h, g, tau = self.h, self.g, self.tau
        dd = delta.d1 if delta is not None else (lambda R: 0.0)

        def rhs(r, y):
            self.calls += 1
            R, T = y
            Hp = h.jet(R)[1] + dd(R)
            gp = g.dg(r)
            G = math.sqrt(1.0 + gp * gp) / math.sqrt(1.0 + Hp * Hp)
            dT = (sig * T + (1.0 - sig * sig) * (R - r)) * G / r - tau.log_slope(r) * T
            dR = (T + (1.0 + sig) * r - sig * R) * G / r
            return [dR, dT]
        return rhs

    def _start(self, Sigma, H2_0):
        """Cubic series at r0 for tau'(0) = 0 (docs/derivations.md D5.2)."""
        sig, r = self.sigma, self.r0
        A = (1.0 + sig) * (Sigma - 1.0)
        gamma = 0.5 * (1.0 / self.g.K**2 - Sigma**2 * H2_0**2)
        t2 = self.tau.t2()
        R3 = ((3.0 - sig) * gamma * Sigma + (gamma - t2) * A) / 8.0
        T3 = (3.0 + sig) * R3 - gamma * Sigma
        return [Sigma * r + R3 * r**3, A * r + T3 * r**3]

    def _integrate(self, rhs, Sigma, H2_0, t_eval=None):
        sol = solve_ivp(rhs, (self.r0, self.g.R_lens), self._start(Sigma, H2_0), method="DOP853",
                        rtol=self.rtol, atol=self.atol, t_eval=t_eval)
        if sol.status != 0:
            raise RuntimeError(f"lens ODE failed at Sigma = {Sigma}: {sol.message}")
        return sol

    # -- shooting and pressure -------------------------------------------------------------
    def solve(self, delta=None) -> LensResult:
        self.calls = 0
        rhs = self._rhs_factory(delta)
        H2_0 = self._H_jet(0.0, delta)[2]
        shots = [0]

        def F(Sigma):
            shots[0] += 1
            return self._integrate(rhs, Sigma, H2_0).y[1, -1]

        Sigma = brentq(F, *self.bracket, xtol=1e-14, rtol=4 * np.finfo(float).eps)
        sol = self._integrate(rhs, Sigma, H2_0, t_eval=self.grid[1:])
        shots[0] += 1
        R = np.concatenate([[0.0], sol.y[0]])
        T = np.concatenate([[0.0], sol.y[1]])
        p = self._pressure(R, T, Sigma, delta, rhs, H2_0)
        return LensResult(self.grid.copy(), R, T, p, Sigma, R[-1], shots[0], self.calls)

    def _pressure(self, R, T, Sigma, delta, rhs, H2_0):
        """Exact Eq (p), docs/derivations.md D7.1: p = -(1/R)[(s + R s_R) N + R s N_r / R']."""
        C = self.E / (1.0 - self.sigma**2)
        p = np.empty_like(R)
        tau0 = self.tau.jet(0.0)[0]
        p[0] = -2.0 * self.E * tau0 * (Sigma - 1.0) / (1.0 - self.sigma) * H2_0  # docs/derivations.md D7.2
        for j in range(1, R.size):
            r = self.grid[j]
            dR, dT = rhs(r, (R[j], T[j]))
            _, H1, H2 = self._H_jet(R[j], delta)
            w = 1.0 + H1 * H1
            s, s_R = H1 / math.sqrt(w), H2 / w**1.5
            t, t1, _ = self.tau.jet(r)
            N = C * t * T[j] / r
            N_r = C * ((t1 * T[j] + t * dT) / r - t * T[j] / r**2)
            p[j] = -((s + R[j] * s_R) * N + R[j] * s * N_r / dR) / R[j]
        return p
