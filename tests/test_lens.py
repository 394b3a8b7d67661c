"""Tests of the Maki-Ross lens solver (eyelens.lens over cpp/lens.cpp).

Three kinds: verification against an independent scipy implementation written here, regression
against the numbers of docs/derivations.md D16.1, D16.2 (computed there by an independent cross-check), and
robustness (no root, leaving the surface, bad input).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from eyelens import _core, geometry, lens
from eyelens.errors import ParameterError, SolverError

SIGMA = 0.49  # sigma_lens
E_LENS = 0.1  # MPa
TAU = 0.01  # cm (100 um)

# Paper Table A2 limbus coefficients as printed. docs/derivations.md D16 (its paper mode used the printed l_i) computed "paper mode" with
# these (and the sag-based z_s, full-precision a_c, b_c); geometry's paper mode re-derives them
# exactly C1 instead, which moves Sigma by ~4e-7 (docs/derivations.md D1.4).
PRINTED_L = {
    "flat_cornea": (25.902, 536.827, 6900.432, -42.384, 545.984, -5042.020),
    "average": (24.847, 502.197, 6099.372, -42.384, 545.984, -5042.020),
    "steep_cornea": (24.349, 485.789, 5760.904, -42.384, 545.984, -5042.020),
    "flat_sclera": (24.847, 502.197, 6099.372, -46.058, 670.302, -6614.444),
}


def printed_surface(name: str):
    e = geometry.eye(name)
    return _core.OcularSurface(e.a_c, e.b_c, e.r_cornea, e.r_sclera, list(PRINTED_L[name]), e.z_s, e.R_s, e.R_eye)


def core_solve(surface, lens_shape, thickness, rtol=1e-12, grid=None, **opts):
    """The C++ solver on an explicit core surface (for the printed-coefficient surfaces)."""
    s = lens.default_grid(lens_shape.R_lens) if grid is None else grid
    o = _core.LensOptions(rtol=rtol, atol=1e-20, **opts)
    return _core.solve_lens(surface, None, lens_shape.core, thickness.core, E_LENS, SIGMA, s, o)


# ---------------------------------------------------------------------------------------------
# Independent reference: scipy DOP853 + brentq, surface evaluated here in pure Python.
def surface_jet(eye: geometry.EyeShape, l=None):
    """(h, h', h'') of the paper's piecewise surface (docs/derivations.md D1), written independently."""
    a_c, b_c, z_s, R_s = eye.a_c, eye.b_c, eye.z_s, eye.R_s
    rc, rs = eye.r_cornea, eye.r_sclera
    l1, l2, l3, l4, l5, l6 = eye.limbus_coefficients if l is None else l
    k = (b_c / a_c) ** 2

    def jet(R):
        if R < rc:
            q = b_c * b_c - k * R * R
            return -b_c + math.sqrt(q), -k * R / math.sqrt(q), -k / math.sqrt(q) - k * k * R * R / q**1.5
        if R <= rs:
            x, y = R - rs, R - rc  # h = x^3 (l1 + l2 y + l3 y^2) + y^3 (l4 + l5 x + l6 x^2)
            P, P1, P2 = l1 + l2 * y + l3 * y * y, l2 + 2 * l3 * y, 2 * l3
            Q, Q1, Q2 = l4 + l5 * x + l6 * x * x, l5 + 2 * l6 * x, 2 * l6
            h = x**3 * P + y**3 * Q
            h1 = 3 * x * x * P + x**3 * P1 + 3 * y * y * Q + y**3 * Q1
            h2 = 6 * x * P + 6 * x * x * P1 + x**3 * P2 + 6 * y * Q + 6 * y * y * Q1 + y**3 * Q2
            return h, h1, h2
        c = math.sqrt(R_s * R_s - R * R)
        return z_s + c, -R / c, -R_s * R_s / c**3

    return jet


def reference_lens(jet, lens_shape, grid, r0=1e-4):
    """Sigma and p on `grid` for constant thickness, by DOP853 (rtol 1e-12) and brentq."""
    K, b, RL = lens_shape.K, lens_shape.b, lens_shape.R_lens

    def g1(r):
        return -(r / K) / math.sqrt(1 - r * r / (K * b))

    def rhs(r, y):
        T, R = y
        G = math.sqrt((1 + g1(r) ** 2) / (1 + jet(R)[1] ** 2))
        return [(SIGMA * T + (1 - SIGMA**2) * (R - r)) * G / r, (T + (1 + SIGMA) * r - SIGMA * R) * G / r]

    kH, kg = -jet(0.0)[2], 1 / K

    def start(S):  # docs/derivations.md D5.2 with tau' = 0
        A = (1 + SIGMA) * (S - 1)
        gam = 0.5 * (kg * kg - S * S * kH * kH)
        R3 = ((3 - SIGMA) * gam * S + gam * A) / 8
        T3 = (3 + SIGMA) * R3 - gam * S
        return [A * r0 + T3 * r0**3, S * r0 + R3 * r0**3]

    def ivp(S, dense=False):
        return solve_ivp(rhs, (r0, RL), start(S), method="DOP853", rtol=1e-12, atol=1e-20, dense_output=dense)

    S = brentq(lambda S: ivp(S).y[0, -1], 0.95, 1.05, xtol=1e-15)
    sol = ivp(S, dense=True)
    C = E_LENS / (1 - SIGMA**2)
    p = np.empty_like(grid)
    p[0] = 2 * E_LENS * TAU * (S - 1) * kH / (1 - SIGMA)  # docs/derivations.md D7.2
    for i, r in enumerate(grid[1:], start=1):
        T, R = sol.sol(r)
        dT, dR = rhs(r, [T, R])
        _, H1, H2 = jet(R)
        w = 1 + H1 * H1
        s, sR = H1 / math.sqrt(w), H2 / w**1.5
        N = C * TAU * T / r
        Nr = C * (TAU * dT / r - TAU * T / r**2)
        p[i] = -((s + R * sR) * N + R * s * Nr / dR) / R
    return S, p


@pytest.fixture(scope="module")
def thick100():
    return geometry.Thickness.constant(100)


@pytest.fixture(scope="module")
def reference_c2():
    eye, ln = geometry.eye("average"), geometry.lens("average")
    return reference_lens(surface_jet(eye), ln, lens.default_grid(ln.R_lens))


@pytest.fixture(scope="module")
def rigid_c2(thick100):
    return lens.solve_rigid(geometry.eye("average"), geometry.lens("average"), thick100, rtol=1e-12, atol=1e-20)


@pytest.fixture(scope="module")
def rigid_paper(thick100):
    return core_solve(printed_surface("average"), geometry.lens("average"), thick100)


# ---------------------------------------------------------------------------------------------
# Verification against the independent implementation.
def test_matches_scipy_reference_c2(reference_c2, rigid_c2):
    # Both sides integrate at rtol 1e-12; Sigma agrees to ~1e-12, and p ~ (Sigma-1) amplifies a
    # Sigma error by 1/(Sigma-1) ~ 170, so 1e-8 (the bound) holds with a wide margin.
    S_ref, p_ref = reference_c2
    assert rigid_c2.Sigma == pytest.approx(S_ref, rel=1e-8, abs=0)
    assert np.max(np.abs(rigid_c2.p - p_ref)) <= 1e-8 * np.max(np.abs(p_ref))


def test_matches_scipy_reference_paper(rigid_paper):
    # Paper mode has h'' jumps at R = 0.5 and 0.7 (docs/derivations.md D1.4); both integrators must step
    # across the kinks of the right-hand side, so this is the harder of the two comparisons.
    ln = geometry.lens("average")
    S_ref, p_ref = reference_lens(surface_jet(geometry.eye("average"), PRINTED_L["average"]), ln,
                                  lens.default_grid(ln.R_lens))
    assert rigid_paper.Sigma == pytest.approx(S_ref, rel=1e-8, abs=0)
    assert np.max(np.abs(np.asarray(rigid_paper.p) - p_ref)) <= 1e-8 * np.max(np.abs(p_ref))


def test_sigma_error_proportional_to_rtol(rigid_c2, thick100):
    # CVODE's variable-order Adams method keeps the global error roughly proportional to the
    # tolerance ("tolerance proportionality"), not to a fixed power of a step: measured errors
    # scatter between 0.02 and 3 rtol because step and order choices are discrete. Over eight
    # decades the fitted log-log slope must be ~1 (0.79-0.86 measured), and no error may exceed
    # 10 rtol. The reference is the rtol 1e-12 solution (itself within ~1e-12, test above).
    eye, ln = geometry.eye("average"), geometry.lens("average")
    rtols = 10.0 ** -np.arange(4, 12)
    errs = np.array([abs(lens.solve_rigid(eye, ln, thick100, rtol=rt, atol=1e-8 * rt).Sigma - rigid_c2.Sigma)
                     for rt in rtols])
    assert np.all(errs <= 10 * rtols)
    slope = np.polyfit(np.log10(rtols), np.log10(np.maximum(errs, 1e-16)), 1)[0]
    assert 0.7 <= slope <= 1.3


# ---------------------------------------------------------------------------------------------
# Regression against docs/derivations.md D16.1 (rigid eye, average lens, tau = 100 um, E_lens = 0.1).
def test_known_values_c2(rigid_c2):
    r = rigid_c2
    assert r.Sigma == pytest.approx(1.0060004539, abs=6e-11)  # 10 decimals printed
    assert r.p0 == pytest.approx(3.0363e-5, abs=0.00005e-5)  # docs/derivations.md D7.2, 5 digits
    assert r.p_min == pytest.approx(-3.909e-5, abs=0.0005e-5)
    assert r.s_p_min == pytest.approx(0.546, abs=5e-4)
    assert r.R[np.argmin(r.p)] == pytest.approx(0.530, abs=5e-4)
    assert r.p_edge == pytest.approx(2.6707e-5, abs=0.00005e-5)
    assert r.R_edge == pytest.approx(0.721441, abs=5e-7)
    assert r.T[1] / r.s[1] == pytest.approx(8.94e-3, abs=0.005e-3)  # T/r -> (1+sigma)(Sigma-1)
    eta_um = r.eta_r * 1e4
    assert eta_um[-1] == pytest.approx(214.41, abs=0.005)
    assert np.min(eta_um) == pytest.approx(-163.78, abs=0.005)
    assert r.s[np.argmin(eta_um)] == pytest.approx(0.562, abs=5e-4)
    assert np.min(r.eta_z) * 1e4 == pytest.approx(-370.3, abs=0.05)
    assert np.max(r.eta_z) * 1e4 == pytest.approx(81.7, abs=0.05)


def test_known_values_paper(rigid_paper, thick100):
    r = rigid_paper
    p = np.asarray(r.p)
    assert r.Sigma == pytest.approx(1.0060451274, abs=6e-11)
    assert r.p0 == pytest.approx(3.0589e-5, abs=0.00005e-5)
    assert p.min() == pytest.approx(-3.995e-5, abs=0.0005e-5)
    assert r.p_edge == pytest.approx(2.6575e-5, abs=0.00005e-5)
    assert r.R_edge == pytest.approx(0.721339, abs=5e-7)
    assert (r.R_edge - 0.7) * 1e4 == pytest.approx(213.39, abs=0.005)
    # geometry's paper mode (exactly C1) differs only by the rounding of the printed l_i.
    exact_c1 = lens.solve_rigid(geometry.eye("average", limbus="paper"), geometry.lens("average"), thick100)
    assert abs(exact_c1.Sigma - r.Sigma) < 5e-7  # docs/derivations.md D1.4: the recomputed paper mode moves the rigid-eye Sigma by 4e-7


def last_digit(printed: str) -> float:
    """One unit in the last printed digit of a decimal or e-notation string."""
    mant, _, exp = printed.partition("e")
    dec = len(mant.split(".")[1]) if "." in mant else 0
    return 10.0 ** (-dec + (int(exp) if exp else 0))


def agrees(value: float, printed: str, units: float = 0.5) -> bool:
    return abs(value - float(printed)) <= units * last_digit(printed) * (1 + 1e-9)


ETA_R_TABLE = {  # docs/derivations.md D16.1, eta_r in um at r = 0.1 ... 0.7
    "r": (0.1, 0.2, 0.3, 0.4, 0.5, 0.55, 0.6, 0.65, 0.7),
    "c2": ("5.410", "6.906", "-1.492", "-31.14", "-105.83", "-160.05", "-122.59", "35.89", "214.41"),
    "paper": ("5.454", "6.993", "-1.366", "-30.98", "-105.66", "-162.07", "-125.40", "36.11", "213.39"),
}


@pytest.mark.parametrize("mode", ["c2", "paper"])
def test_eta_r_table(mode, rigid_c2, rigid_paper):
    # 0.55 units of the last digit: docs/derivations.md D16.1 rounds in two stages (see test_preset_table); here
    # paper-mode eta_r(0.5) = -105.65499 um is printed -105.66 (via -105.655).
    r = rigid_c2 if mode == "c2" else rigid_paper
    s, eta = np.asarray(r.s), np.asarray(r.eta_r) * 1e4
    for x, printed in zip(ETA_R_TABLE["r"], ETA_R_TABLE[mode]):
        assert agrees(eta[np.argmin(abs(s - x))], printed, units=0.55), (x, printed)


def zero_crossings(s, p):
    """Linearly interpolated sign changes of p(s)."""
    i = np.nonzero(np.sign(p[:-1]) != np.sign(p[1:]))[0]
    return s[i] - p[i] * (s[i + 1] - s[i]) / (p[i + 1] - p[i])


@pytest.mark.parametrize("mode,first,last", [("c2", "0.424", "0.654"), ("paper", "0.425", "0.655")])
def test_sign_pattern(mode, first, last, rigid_c2, rigid_paper):
    # docs/derivations.md D16.1: p > 0 at the centre and the edge and p < 0 on one interval of reference r.
    # Its printed ends are the grid cells (spacing 0.001) holding the sign changes, named by
    # their left ends: C2 crossings at 0.42449 and 0.65499 are printed [0.424, 0.654].
    r = rigid_c2 if mode == "c2" else rigid_paper
    s, p = np.asarray(r.s), np.asarray(r.p)
    z = zero_crossings(s, p)
    assert len(z) == 2
    for crossing, printed in zip(z, (first, last)):
        assert float(printed) <= crossing < float(printed) + 0.001, (crossing, printed)
    assert p[0] > 0 and p[-1] > 0


# docs/derivations.md D16.2, all shapes, paper mode (printed l_i), rigid eye:
# eye, lens, Sigma, p(0), min p, r(min p), p_edge, eta_r(R_lens) [um], R_e
PRESET_TABLE = [
    ("flat_cornea", "flat", "1.010207", "5.10e-5", "-7.50e-5", "0.570", "1.25e-5", "+103.0", "0.7103"),
    ("flat_cornea", "average", "1.007978", "3.99e-5", "-6.28e-5", "0.561", "2.42e-5", "+195.3", "0.7195"),
    ("flat_cornea", "steep", "1.005557", "2.78e-5", "-5.20e-5", "0.551", "3.66e-5", "+289.3", "0.7289"),
    ("average", "flat", "1.008280", "4.19e-5", "-4.84e-5", "0.557", "1.49e-5", "+121.5", "0.7122"),
    ("average", "average", "1.006045", "3.06e-5", "-4.00e-5", "0.547", "2.66e-5", "+213.4", "0.7213"),
    ("average", "steep", "1.003619", "1.83e-5", "-3.32e-5", "0.534", "3.90e-5", "+307.0", "0.7307"),
    ("steep_cornea", "flat", "1.007521", "3.86e-5", "-3.77e-5", "0.552", "1.52e-5", "+124.7", "0.7125"),
    ("steep_cornea", "average", "1.005291", "2.71e-5", "-3.11e-5", "0.541", "2.70e-5", "+216.4", "0.7216"),
    ("steep_cornea", "steep", "1.002869", "1.47e-5", "-2.67e-5", "0.523", "3.94e-5", "+310.0", "0.7310"),
    ("flat_sclera", "flat", "1.011207", "5.67e-5", "-5.78e-5", "0.615", "-1.06e-6", "-31.7", "0.6968"),
    ("flat_sclera", "average", "1.009171", "4.64e-5", "-4.99e-5", "0.606", "2.84e-6", "+84.2", "0.7084"),
    ("flat_sclera", "steep", "1.006867", "3.48e-5", "-4.24e-5", "0.595", "7.00e-6", "+202.4", "0.7202"),
    ("average", "average_varying", "1.009116", "1.61e-5", "-3.09e-5", "0.591", "1.05e-5", "+226.7", "0.7227"),
]


@pytest.mark.parametrize("row", PRESET_TABLE, ids=lambda r: f"{r[0]}-{r[1]}")
def test_preset_table(row):
    eye_name, lens_name, S, p0, pmin, rmin, pedge, eta_edge, Re = row
    varying = lens_name.endswith("_varying")
    thickness = geometry.Thickness.paper_varying() if varying else geometry.Thickness.constant(100)
    r = core_solve(printed_surface(eye_name), geometry.lens(lens_name.removesuffix("_varying")), thickness)
    p, s = np.asarray(r.p), np.asarray(r.s)
    assert agrees(r.Sigma, S)
    assert agrees((r.R_edge - 0.7) * 1e4, eta_edge)
    assert agrees(r.R_edge, Re)
    assert agrees(s[np.argmin(p)], rmin)
    # The 3-digit pressures were rounded from 4-digit values (double rounding: 1.4846e-5 ->
    # 1.485e-5 -> "1.49e-5"; likewise -3.9946e-5 -> "-4.00e-5", 3.4747e-5 -> "3.48e-5"), so
    # they agree to 0.55 units of the last printed digit rather than 0.5.
    for value, printed in ((r.p0, p0), (p.min(), pmin), (r.p_edge, pedge)):
        assert agrees(value, printed, units=0.55), (value, printed)
    # Sign pattern: positive at the centre, negative minimum in the limbus, positive edge except
    # for the flat sclera with the flat lens, whose edge is compressed (docs/derivations.md D16.2).
    assert r.p0 > 0 and p.min() < 0 and 0.5 < s[np.argmin(p)] < 0.62
    exception = (eye_name, lens_name) == ("flat_sclera", "flat")
    assert (r.p_edge < 0) == exception and (r.R_edge < 0.7) == exception
    assert np.sign(p[-1]) == np.sign(r.p_edge)


# ---------------------------------------------------------------------------------------------
# The deformed surface H = h + delta.
def test_constant_delta_changes_only_eta_z(rigid_c2, thick100):
    # Equal B-spline coefficients sum to the constant (partition of unity): H = h + c has the
    # same slope and curvature, so Sigma, R and p are unchanged and eta_z moves by c.
    c = 3e-4
    delta = _core.EvenSpline(0.04, [c] * 26)
    r = lens.solve(geometry.eye("average"), geometry.lens("average"), thick100, delta=delta,
                   rtol=1e-12, atol=1e-20)
    assert r.Sigma == rigid_c2.Sigma
    # The spline's derivatives are c times sums of B-spline derivatives that cancel to round-off.
    np.testing.assert_allclose(r.p, rigid_c2.p, rtol=1e-13, atol=0)
    np.testing.assert_allclose(r.eta_z - rigid_c2.eta_z, c, rtol=0, atol=1e-15)


def test_apex_pressure_uses_the_spline_curvature(thick100):
    # delta = eps R^2 lies in the even cubic spline space (fit exact to round-off), so H''(0)
    # = h''(0) + 2 eps; p(0) must follow docs/derivations.md D7.2 with that curvature, and the exact
    # formula at the first grid point must continue it (p - p0 = O(r^2) ~ 1e-4 relative).
    eps = 0.05
    x = np.linspace(0, 0.95, 200)
    delta = _core.EvenSpline.fit(list(x), list(eps * x * x), 0.04, 0.95)
    eye = geometry.eye("average")
    r = lens.solve(eye, geometry.lens("average"), thick100, delta=delta)
    H2 = eye.eval([0.0])[2][0] + 2 * eps
    assert r.p0 == pytest.approx(-2 * E_LENS * TAU * (r.Sigma - 1) * H2 / (1 - SIGMA), rel=1e-12)
    assert r.p[1] == pytest.approx(r.p0, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# The Python result and robustness.
def test_result_fields(rigid_c2):
    r = rigid_c2
    assert r.s.shape == (701,) and r.s[-1] == 0.7 and np.allclose(np.diff(r.s), 0.001)
    np.testing.assert_allclose(r.eta_abs, np.hypot(r.eta_r, r.eta_z), rtol=1e-15)
    assert r.p[0] == r.p0
    with pytest.raises(ValueError):
        r.p[3] = 0.0  # read-only
    # docs/derivations.md D7.1: the paper's FD agrees with the exact p to 3.2e-3 of max|p| in C2 mode.
    assert np.max(np.abs(r.p_fd - r.p)) <= 3.3e-3 * np.max(np.abs(r.p))
    for a in (r.R, r.T, r.eta_n, r.p, r.p_fd):
        assert np.all(np.isfinite(a))


def test_lens_beyond_the_flat_sclera_is_a_solver_error(thick100):
    # The flat-sclera surface ends at R_eye = 1.2 with a finite slope; a lens of radius 1.1
    # reaches it before T(R_lens) = 0, for every Sigma, so there is no conforming lens.
    wide = geometry.LensShape(K=0.87, z_lens=-0.8, R_lens=1.1)
    with pytest.raises(SolverError, match=r"^surface_domain: no conforming lens.*usable surface ends at R = 1\.19"):
        lens.solve_rigid(geometry.eye("flat_sclera"), wide, thick100)


def test_no_bracket_is_a_solver_error(thick100):
    steep = geometry.LensShape(K=0.5, z_lens=-0.9, R_lens=0.7)  # conforms at Sigma = 0.932
    with pytest.raises(SolverError, match=r"^no_root: .*does not change sign.*F\(0\.95\)"):
        lens.solve(geometry.eye("average"), steep, thick100, max_bracket_expansions=0)
    assert lens.solve(geometry.eye("average"), steep, thick100).Sigma == pytest.approx(0.932, abs=1e-3)


GOOD = dict(E_lens=0.1, nu_lens=0.49)


@pytest.mark.parametrize("kwargs,match", [
    (dict(grid=[0.0, 0.3, 0.6]), "must end at lens.R_lens"),
    (dict(grid=[0.1, 0.3, 0.7]), "must start at 0"),
    (dict(grid=[0.0, 0.5, 0.3, 0.7]), "strictly increasing"),
    (dict(grid=[0.0, 0.7]), "at least 3 points"),
    (dict(grid=[[0.0, 0.35, 0.7]]), "1-D"),
    (dict(grid=[0.0, float("nan"), 0.7]), "finite"),
    (dict(rtol=0.0), r"solver.rtol = 0.0: allowed range is \(1e-14, 0.01\]"),  # the scene keys' names and ranges
    (dict(rtol=0.1), "solver.rtol"),
    (dict(atol=-1e-12), "solver.atol"),
    (dict(E_lens=0.0), r"lens.E = 0.0: allowed range is \(1e-09, 100000\]"),
    (dict(E_lens=2e5), "lens.E"),
    (dict(nu_lens=0.5), r"lens.nu = 0.5: allowed range is \[0, 0.5\)"),
    (dict(integrator="rk4"), "lens.integrator"),
    (dict(r0=0.5), "lens.r0"),
])
def test_bad_input_is_a_parameter_error(kwargs, match, thick100):
    args = {**GOOD, **kwargs}
    with pytest.raises(ParameterError, match=match):
        lens.solve(geometry.eye("average"), geometry.lens("average"), thick100, **args)


def test_wrong_types_are_parameter_errors(thick100):
    with pytest.raises(ParameterError, match="eye: expected"):
        lens.solve_rigid("average", geometry.lens("average"), thick100)
    with pytest.raises(ParameterError, match="delta: expected"):
        lens.solve(geometry.eye("average"), geometry.lens("average"), thick100, delta=np.zeros(3))
