"""Geometry of eye and lens: continuity, the paper's tables, docs/derivations.md D1–D3 numbers, bad input.

Reference numbers come from the paper (Tables A1, A2) and docs/derivations.md D1–D3; where docs/derivations.md
prints three decimals the tolerance is half a unit of the last printed digit.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eyelens.errors import ParameterError
from eyelens.geometry import (EYE_PRESETS, LENS_PRESETS, EyeShape, LensShape, Thickness,
                              check_fit, eye, lens)

HALF_3DP = 5e-4  # half a unit in the third decimal: docs/derivations.md D1–D3 / paper numbers printed to 3 decimals
HALF_6DP = 5e-7  # same for 6 decimals


# -- the three pieces of h, written out independently of the C++ core (docs/derivations.md D1) ------
def cornea_jet(e, r):
    k = e.b_c**2 / e.a_c**2
    q = e.b_c**2 - k * r * r
    return -e.b_c + math.sqrt(q), -k * r / math.sqrt(q), -k / math.sqrt(q) - k * k * r * r / q**1.5


def sclera_jet(e, r):
    s = math.sqrt(e.R_s**2 - r * r)
    return e.z_s + s, -r / s, -e.R_s**2 / s**3


def limbus_jet(e, r):
    l1, l2, l3, l4, l5, l6 = e.limbus_coefficients
    a, b = r - e.r_sclera, r - e.r_cornea
    P, P1, P2 = l1 + l2 * b + l3 * b * b, l2 + 2 * l3 * b, 2 * l3
    Q, Q1, Q2 = l4 + l5 * a + l6 * a * a, l5 + 2 * l6 * a, 2 * l6
    return (a**3 * P + b**3 * Q,
            3 * a * a * P + a**3 * P1 + 3 * b * b * Q + b**3 * Q1,
            6 * a * P + 6 * a * a * P1 + a**3 * P2 + 6 * b * Q + 6 * b * b * Q1 + b**3 * Q2)


def jumps(e):
    """(value, slope, curvature) jumps right minus left at r_cornea and at r_sclera."""
    at_c = np.subtract(limbus_jet(e, e.r_cornea), cornea_jet(e, e.r_cornea))
    at_s = np.subtract(sclera_jet(e, e.r_sclera), limbus_jet(e, e.r_sclera))
    return at_c, at_s


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_core_evaluates_the_three_pieces(name):
    e = eye(name)
    for piece, r in ((cornea_jet, [0.0, 0.2, 0.49]), (limbus_jet, [0.5, 0.6, 0.7]),
                     (sclera_jet, [0.71, 1.0, 1.19])):
        want = np.array([piece(e, x) for x in r]).T
        got = np.array(e.eval(np.array(r)))
        # l_i ~ 6e3 multiply (0.2)^3-sized factors: rounding of a few 1e-13 in h''.
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_c2_mode_is_c2_at_both_limbus_bounds(name):
    for jump in jumps(eye(name, limbus="c2")):
        # Matching is exact up to rounding; cancellation among ~100-sized terms costs 1e-13.
        assert np.all(np.abs(jump) < 1e-12), jump


# docs/derivations.md D1.4: h'' jumps (right minus left) of the paper-table surface.
PAPER_CURVATURE_JUMPS = {"flat_cornea": (-4.420, -1.058), "average": (-1.538, -1.058),
                         "steep_cornea": (-0.604, -1.058), "flat_sclera": (-1.538, -0.013)}


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_paper_mode_is_c1_with_the_notes_curvature_jumps(name):
    at_c, at_s = jumps(eye(name, limbus="paper"))
    assert np.all(np.abs(at_c[:2]) < 1e-12) and np.all(np.abs(at_s[:2]) < 1e-12)
    want_c, want_s = PAPER_CURVATURE_JUMPS[name]
    # docs/derivations.md D1.4 gives these from the printed l_i; their 3-decimal rounding moves h'' at a bound
    # by up to (6*0.2 + 6*0.2^2 + 2*0.2^3) * 5e-4 = 7.3e-4.
    assert at_c[2] == pytest.approx(want_c, abs=7.3e-4 + HALF_3DP)
    assert at_s[2] == pytest.approx(want_s, abs=7.3e-4 + HALF_3DP)


# The paper's Table A2, l_1..l_6 as printed.
PRINTED_L = {
    "flat_cornea": (25.902, 536.827, 6900.432, -42.384, 545.984, -5042.020),
    "average": (24.847, 502.197, 6099.372, -42.384, 545.984, -5042.020),
    "steep_cornea": (24.349, 485.789, 5760.904, -42.384, 545.984, -5042.020),
    "flat_sclera": (24.847, 502.197, 6099.372, -46.058, 670.302, -6614.444),
}
# docs/derivations.md D1.3, the C2 solution.
C2_L = {
    "flat_cornea": (25.902, 536.827, 6624.203, -42.384, 545.984, -5108.169),
    "average": (24.847, 502.197, 6003.215, -42.384, 545.984, -5108.169),
    "steep_cornea": (24.349, 485.789, 5723.171, -42.384, 545.984, -5108.169),
    "flat_sclera": (24.847, 502.197, 6003.215, -46.058, 670.302, -6615.240),
}


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_paper_mode_reproduces_table_a2(name):
    got = eye(name, limbus="paper").limbus_coefficients
    np.testing.assert_allclose(got, PRINTED_L[name], rtol=0, atol=HALF_3DP)


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_c2_coefficients_match_notes(name):
    got = eye(name, limbus="c2").limbus_coefficients
    np.testing.assert_allclose(got, C2_L[name], rtol=0, atol=HALF_3DP)


# docs/derivations.md D1.1 (a_c, b_c) and D1.2 (z_s, h(R_eye)).
SHAPE_NUMBERS = {"flat_cornea": (0.592662, 0.447450, -1.313750, -1.313750),
                 "average": (0.639081, 0.527000, -1.313750, -1.313750),
                 "steep_cornea": (0.679947, 0.604350, -1.313750, -1.313750),
                 "flat_sclera": (0.639081, 0.527000, -4.621243, -0.481666)}


@pytest.mark.parametrize("name", EYE_PRESETS)
def test_eye_derived_parameters_match_notes(name):
    e = eye(name)
    got = (e.a_c, e.b_c, e.z_s, e.z_bottom)
    np.testing.assert_allclose(got, SHAPE_NUMBERS[name], rtol=0, atol=HALF_6DP)
    assert e.h(e.sag_chord) == pytest.approx(-e.sag, abs=1e-14)  # z_s is defined by the sag
    assert e.eval(0.0)[2] == pytest.approx(-1.0 / e.K_c, rel=1e-14)  # apex curvature


@pytest.mark.parametrize("name", EYE_PRESETS)
@pytest.mark.parametrize("mode", ["c2", "paper"])
def test_h_strictly_decreasing(name, mode):
    e = eye(name, limbus=mode)
    r = np.linspace(0.0, e.R_eye, 200001)
    h, h1, _ = e.eval(r)
    assert np.all(np.diff(h) < 0)
    assert np.all(h1[1:] < 0)


# docs/derivations.md D2: b recomputed from g(R_lens) = z_lens.
LENS_B = {"flat": 0.849034, "average": 0.809483, "steep": 0.791020}


@pytest.mark.parametrize("name", LENS_PRESETS)
def test_lens_posterior(name):
    L = lens(name)
    assert L.b == pytest.approx(LENS_B[name], abs=HALF_6DP)
    assert L.g(L.R_lens) == pytest.approx(L.z_lens, abs=1e-14)
    g, g1, g2 = L.eval(0.0)
    assert g == 0.0 and g1 == 0.0 and g2 == pytest.approx(-1.0 / L.K, rel=1e-14)


def test_varying_thickness_matches_notes():
    t = Thickness.paper_varying()
    r = np.linspace(0.0, 0.7, 700001)  # 1e-6 cm grid: locates the maximum to 1e-6
    tau = t.eval(r)[0]
    i = np.argmax(tau)
    assert tau[0] == pytest.approx(35.0, abs=1e-9)     # G1, G2 tails at 0 are < 1e-20 um
    assert tau[i] == pytest.approx(269.008, abs=HALF_3DP)
    assert r[i] == pytest.approx(0.62279, abs=HALF_6DP * 10)  # docs/derivations.md D3 prints 0.62279
    assert tau[-1] == pytest.approx(37.113, abs=HALF_3DP)


def test_constant_thickness():
    tau, d1, d2 = Thickness.constant(100).eval(np.array([0.0, 0.35, 0.7]))
    assert np.all(tau == 100.0) and np.all(d1 == 0) and np.all(d2 == 0)


# -- bad input: ParameterError naming the key ---------------------------------------------------------
@pytest.mark.parametrize("make, key", [
    (lambda: eye("average", e2=1.0), "eye.e2"),
    (lambda: eye("average", e2=-0.01), "eye.e2"),
    (lambda: eye("average", e2=float("nan")), "eye.e2"),
    (lambda: eye("average", R_eye=1.3), "eye.R_eye"),      # R_eye > R_s
    (lambda: eye("average", r_sclera=0.45), "eye.r_sclera"),
    (lambda: eye("average", limbus="C3"), "eye.limbus"),
    (lambda: eye("round"), "eye.shape"),
    (lambda: lens("average", z_lens=-0.6), "lens.z_lens"),  # below -R^2/K: wider than its ellipse
    (lambda: lens("average", z_lens=-0.25), "lens.z_lens"),  # shallower than the apex parabola
    (lambda: lens("average", K=0.0), "lens.K"),
    (lambda: check_fit(eye("average"), LensShape(K=0.87, z_lens=-1.0, R_lens=1.2)), "lens.R_lens"),
    (lambda: check_fit(eye("average", R_eye=0.75), lens("average", R_lens=0.75, z_lens=-0.42)), "lens.R_lens"),
    (lambda: Thickness.constant(0.0), "lens.tau"),
    (lambda: Thickness.constant(-5.0), "lens.tau"),
    (lambda: Thickness.paper_varying(tau_cent=-1.0), "lens.thickness.tau_cent"),
    (lambda: Thickness.paper_varying(r_max=float("nan")), "lens.thickness.r_max"),
    (lambda: Thickness.tabulated([0, 0.3, 0.7], [35, 0, 40]), "lens.thickness.tau"),
    (lambda: Thickness.tabulated([0, 0.7, 0.3], [35, 40, 40]), "lens.thickness.r"),
    (lambda: Thickness.tabulated([0, 0.3, 0.3, 0.7], [35, 40, 40, 40]), "lens.thickness.r"),
    (lambda: Thickness.tabulated([0, 0.7], [35, 40]), "lens.thickness"),
    (lambda: Thickness.tabulated([0, float("nan"), 0.7], [35, 40, 40]), "lens.thickness"),
    (lambda: Thickness.tabulated([0, 0.3, 0.7], [35, float("nan"), 40]), "lens.thickness"),
    (lambda: Thickness.tabulated([0, 0.3, 0.7], ["a", "b", "c"]), "lens.thickness"),
])
def test_bad_input_names_the_parameter(make, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        make()


def test_tabulated_thickness_covers_the_lens():
    t = Thickness.tabulated([0, 0.3, 0.6], [35, 40, 50])
    with pytest.raises(ParameterError, match=r"lens\.thickness\.r"):
        t.check_covers(0.7)


# -- property: random parameters construct a finite shape or raise ParameterError ------------------
def wide(lo, hi):
    """Mostly plausible values, sometimes anything (NaN, inf, huge, negative)."""
    return st.one_of(st.floats(lo, hi), st.floats(allow_nan=True, allow_infinity=True))


@settings(max_examples=150, deadline=None)
@given(K_c=wide(0.2, 2.2), e2=wide(-0.1, 1.1), R_s=wide(0.4, 6.0), R_eye=wide(0.4, 6.0),
       r_cornea=wide(0.0, 1.0), r_sclera=wide(0.0, 1.5), sag=wide(0.0, 1.0),
       sag_chord=wide(0.4, 2.0), limbus=st.sampled_from(["c2", "paper"]))
def test_random_eye_is_finite_or_rejected(K_c, e2, R_s, R_eye, r_cornea, r_sclera, sag, sag_chord, limbus):
    try:
        e = EyeShape(K_c=K_c, e2=e2, R_s=R_s, R_eye=R_eye, r_cornea=r_cornea, r_sclera=r_sclera,
                     sag=sag, sag_chord=sag_chord, limbus=limbus)
    except ParameterError:
        return
    r = np.linspace(0.0, e.R_eye, 2001)
    h, h1, h2 = e.eval(r)
    assert np.all(np.isfinite(h))
    assert np.all(np.isfinite(h1[:-1])) and np.all(np.isfinite(h2[:-1]))  # h' = -inf only at R_s
    assert np.all(np.diff(h) < 0)


@settings(max_examples=150, deadline=None)
@given(K=wide(0.2, 3.5), z_lens=wide(-2.5, 0.1), R_lens=wide(0.05, 2.5))
def test_random_lens_is_finite_or_rejected(K, z_lens, R_lens):
    try:
        L = LensShape(K=K, z_lens=z_lens, R_lens=R_lens)
    except ParameterError:
        return
    g, g1, g2 = L.eval(np.linspace(0.0, L.R_lens, 501))
    assert np.all(np.isfinite(g)) and np.all(np.isfinite(g1)) and np.all(np.isfinite(g2))
    # g(R_lens) = z_lens defines b; relative rounding grows like 1/(1 - R^2/(K b)).
    assert g[-1] == pytest.approx(L.z_lens, rel=1e-9, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(tau_cent=wide(0.5, 2100), tau_inc=wide(-1, 2100), r_inc=wide(-0.1, 2.1),
       c_inc=wide(0, 2.1), tau_max=wide(0.5, 2100), r_max=wide(-0.1, 2.1), c_max=wide(0, 2.1))
def test_random_gaussian_thickness_is_positive_or_rejected(tau_cent, tau_inc, r_inc, c_inc, tau_max, r_max, c_max):
    try:
        t = Thickness.paper_varying(c_inc=c_inc, tau_cent=tau_cent, tau_inc=tau_inc, r_inc=r_inc,
                                    tau_max=tau_max, r_max=r_max, c_max=c_max)
    except ParameterError:
        return
    tau, d1, d2 = t.eval(np.linspace(0.0, 2.0, 2001))
    assert np.all(np.isfinite(tau)) and np.all(tau > 0) and np.all(np.isfinite(d1)) and np.all(np.isfinite(d2))


@settings(max_examples=100, deadline=None)
@given(r=st.lists(wide(0.0, 1.0), min_size=0, max_size=7), tau=st.lists(wide(-10, 300), min_size=0, max_size=7),
       constant=wide(-10, 2100))
def test_random_tabulated_or_constant_thickness(r, tau, constant):
    for make in (lambda: Thickness.tabulated(r, tau), lambda: Thickness.constant(constant)):
        try:
            t = make()
        except ParameterError:
            continue
        end = t.r[-1] if t.kind == "tabulated" else 1.0
        v, d1, d2 = t.eval(np.linspace(0.0, end, 1001))
        assert np.all(np.isfinite(v)) and np.all(v > 0) and np.all(np.isfinite(d1)) and np.all(np.isfinite(d2))


# -- figures --------------------------------------------------------------------------------------------
def test_eye_geometry_and_thickness_figures_write_pngs(tmp_path):
    from eyelens.plots.geometry import eye_geometry_figure, thickness_figure

    for f, name in ((eye_geometry_figure, "eye_geometry.png"), (thickness_figure, "tau.png")):
        path = f(tmp_path / name)
        assert path.stat().st_size > 10_000
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
