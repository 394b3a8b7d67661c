"""Speed of the lens solver: C++/CVODE shooting versus scipy solve_ivp + brentq.

Rigid average eye (C2 mode), average lens, tau = 100 um. For each relative tolerance rtol
(atol = 1e-8 rtol, so that rtol governs the error; see cpp/lens.hpp) it reports

* the full shooting solve (bracket, Brent, final integration with output at the 0.001 cm grid
  and the pressure) for the three CVODE variants, and the same shooting done with scipy
  (DOP853 + brentq, the right-hand side in pure Python, no grid output);
* one integration at the converged Sigma;
* the error in Sigma against a tight reference (C++ at rtol 1e-13, checked against scipy in
  tests/test_lens.py).

Run: PYTHONPATH=python python bench/lens_speed.py  (prints a Markdown table).
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from eyelens import _core, geometry, lens

SIGMA = 0.49
RTOLS = [10.0**-k for k in range(4, 13)]
INTEGRATORS = ["adams", "adams_newton", "bdf"]


def per_call(fn, min_time=0.2):
    """Seconds per call (best of 5 batches) over repeated batches lasting about min_time in total."""
    fn()
    n, t = 1, 0.0
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        t = time.perf_counter() - t0
        if t > min_time / 5:
            break
        n *= 2
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n)
    return float(np.min(times))  # the least disturbed batch (the machine is shared)


# ---- scipy version: same model and series, surface slope in pure Python ---------------------
def scipy_problem(eye, ln):
    a_c, b_c, z_s, R_s = eye.a_c, eye.b_c, eye.z_s, eye.R_s
    rc, rs = eye.r_cornea, eye.r_sclera
    l1, l2, l3, l4, l5, l6 = eye.limbus_coefficients
    k = (b_c / a_c) ** 2
    K, b, RL = ln.K, ln.b, ln.R_lens

    def h1(R):
        if R < rc:
            return -k * R / math.sqrt(b_c * b_c - k * R * R)
        if R <= rs:
            x, y = R - rs, R - rc
            return (3 * x * x * (l1 + l2 * y + l3 * y * y) + x**3 * (l2 + 2 * l3 * y)
                    + 3 * y * y * (l4 + l5 * x + l6 * x * x) + y**3 * (l5 + 2 * l6 * x))
        return -R / math.sqrt(R_s * R_s - R * R)

    counter = [0]

    def rhs(r, y):
        counter[0] += 1
        T, R = y
        g1 = -(r / K) / math.sqrt(1 - r * r / (K * b))
        G = math.sqrt((1 + g1 * g1) / (1 + h1(R) ** 2))
        return [(SIGMA * T + (1 - SIGMA**2) * (R - r)) * G / r, (T + (1 + SIGMA) * r - SIGMA * R) * G / r]

    kH = -eye.eval([0.0])[2][0]
    kg = 1 / K
    r0 = 1e-4

    def start(S):
        A = (1 + SIGMA) * (S - 1)
        gam = 0.5 * (kg * kg - S * S * kH * kH)
        R3 = ((3 - SIGMA) * gam * S + gam * A) / 8
        return [A * r0 + ((3 + SIGMA) * R3 - gam * S) * r0**3, S * r0 + R3 * r0**3]

    def F(S, rtol):
        return solve_ivp(rhs, (r0, RL), start(S), method="DOP853", rtol=rtol, atol=1e-8 * rtol).y[0, -1]

    def shoot(rtol):
        return brentq(lambda S: F(S, rtol), 0.95, 1.05, xtol=1e-14)

    return F, shoot, counter


def main():
    eye, ln, th = geometry.eye("average"), geometry.lens("average"), geometry.Thickness.constant(100)
    grid = lens.default_grid(ln.R_lens)
    ref = lens.solve_rigid(eye, ln, th, rtol=1e-13, atol=1e-21).Sigma
    F_scipy, shoot_scipy, counter = scipy_problem(eye, ln)

    rows = []
    for rtol in RTOLS:
        for name in INTEGRATORS:
            kw = dict(rtol=rtol, atol=1e-8 * rtol, integrator=name)
            sol = lens.solve(eye, ln, th, 0.1, SIGMA, grid, **kw)
            t_solve = per_call(lambda: lens.solve(eye, ln, th, 0.1, SIGMA, grid, **kw))
            opt = _core.LensOptions(rtol=rtol, atol=1e-8 * rtol, integrator=lens.INTEGRATORS[name])
            args = (eye.core, None, ln.core, th.core, SIGMA, sol.Sigma, [], opt)
            shot = _core.shoot_lens(*args)
            t_shot = per_call(lambda: _core.shoot_lens(*args))
            rows.append((rtol, f"CVODE {name}", t_solve, sol.shoot_iterations, sol.rhs_evaluations,
                         t_shot, shot.rhs_evaluations, abs(sol.Sigma - ref)))
        counter[0] = 0
        S = shoot_scipy(rtol)
        n_rhs = counter[0]
        t_solve = per_call(lambda: shoot_scipy(rtol), min_time=0.5)
        counter[0] = 0
        F_scipy(S, rtol)
        n_shot = counter[0]
        t_shot = per_call(lambda: F_scipy(S, rtol), min_time=0.5)
        # brentq does not report its evaluation count directly: RHS per solve / RHS per shot.
        rows.append((rtol, "scipy DOP853+brentq", t_solve, round(n_rhs / max(n_shot, 1)), n_rhs, t_shot, n_shot,
                     abs(S - ref)))

    print("| rtol | method | solve [ms] | shots | RHS / solve | one integration [ms] | RHS / integration | abs(Sigma - ref) |")
    print("|---|---|---|---|---|---|---|---|")
    for rtol, name, ts, nshots, nrhs, t1, n1, err in rows:
        print(f"| {rtol:.0e} | {name} | {1e3 * ts:.3f} | {nshots} | {nrhs} | {1e3 * t1:.4f} | {n1} | {err:.1e} |")
    print(f"\nreference Sigma = {ref:.13f} (C++ at rtol 1e-13); Python {sys.version.split()[0]}")


if __name__ == "__main__":
    main()
