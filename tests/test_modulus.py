"""The heterogeneous Young's modulus: docs/derivations.md D12 numbers, continuity, monotonicity, errors."""
import math

import numpy as np
import pytest

from eyelens.errors import ParameterError
from eyelens.geometry import eye
from eyelens.modulus import HeterogeneousModulus

HALF_3DP = 5e-4  # docs/derivations.md D12 prints three decimals
PHI = np.linspace(0.0, math.pi / 2, 400001)  # 4e-6 rad steps: extrema located to ~1e-6 cm


@pytest.fixture(scope="module", params=["c2", "paper"])
def E(request):
    return HeterogeneousModulus(eye("average", limbus=request.param))


def test_limbus_angles(E):
    assert math.degrees(E.phi_05) == pytest.approx(65.847, abs=HALF_3DP)
    assert math.degrees(E.phi_07) == pytest.approx(54.315, abs=HALF_3DP)
    assert E.d_cent == pytest.approx(1.09, abs=1e-15)


def test_rho_ranges():
    # docs/derivations.md D12 numbers are for the C2 surface; the paper-table limbus dips 4.4e-4 cm deeper.
    E = HeterogeneousModulus(eye("average", limbus="c2"))
    rho_out, rho_mid = E.rho_out(PHI), E.rho_mid(PHI)
    assert rho_out.min() == pytest.approx(1.1923, abs=5e-5)  # docs/derivations.md D12 prints 1.1923
    assert rho_out.max() == pytest.approx(1.31375, abs=5e-6)
    assert rho_mid.min() == pytest.approx(1.1423, abs=5e-5)
    assert rho_mid.max() == pytest.approx(1.2637, abs=5e-5)
    # The minimum of rho_out sits at r = 0.591 on Gamma_out (docs/derivations.md D12).
    phi_min = PHI[np.argmin(rho_out)]
    assert rho_out.min() * math.cos(phi_min) == pytest.approx(0.591, abs=HALF_3DP)
    # Along rays the outer layer is 0.0500-0.0541 cm thick (docs/derivations.md D12).
    assert np.max(rho_out - rho_mid) == pytest.approx(0.0541, abs=5e-5)


def test_rho_out_is_the_ray_intersection_with_gamma_out(E):
    e = E.eye
    r = np.concatenate([np.linspace(0, 0.7, 301), np.linspace(0.7, 1.2, 51)])
    rho, phi = E.polar(r, e.h(r))
    # Linear interpolation of a table 3.5e-5 cm apart: error ~1e-9 cm.
    np.testing.assert_allclose(E.rho_out(phi), rho, rtol=0, atol=1e-8)


def test_rho_mid_is_the_ray_intersection_with_the_normal_offset(E):
    e = E.eye
    r = np.linspace(0.0, 1.19, 400)
    h = e.h(r)
    nr, nz = e.normal(r)
    rho, phi = E.polar(r - 0.05 * nr, h - 0.05 * nz)
    np.testing.assert_allclose(E.rho_mid(phi), rho, rtol=0, atol=1e-8)


def test_outer_layer_thickness_along_rays(E):
    t = E.rho_out(PHI) - E.rho_mid(PHI)
    # Both rho tables are interpolated linearly (error ~2e-10 cm); on the sclera they are exact.
    assert t.min() == pytest.approx(0.05, abs=1e-9)
    assert np.all(t[PHI < E.phi_07] == pytest.approx(0.05, abs=1e-12))


def test_values_at_landmarks(E):
    e = E.eye
    assert E(0.0, 0.0) == 0.2                        # apex: cornea
    r = np.linspace(0.75, 1.2, 10)
    assert np.all(E(r, e.h(r)) == 1.0)               # scleral surface
    assert E(0.3, -1.0) == 1.17e-6 and E(0.0, -0.5) == 1.17e-6  # vitreous
    # On the axis the middle region spans z in [z_s + d_cent, -0.05] = [-0.22375, -0.05].
    z = np.array([-0.2238, -0.2237, -0.0501, -0.0499])
    assert E.region(np.zeros(4), z).tolist() == [0, 1, 1, 2]


def test_limbus_interpolation_in_phi(E):
    phi = np.linspace(E.phi_07, E.phi_05, 11)
    want = 1.0 + (0.2 - 1.0) * (phi - E.phi_07) / (E.phi_05 - E.phi_07)
    np.testing.assert_allclose(E.E_out(phi), want, rtol=1e-14)
    rho = E.rho_out(phi) - 0.01  # inside the outer layer
    np.testing.assert_allclose(E(rho * np.cos(phi), E.z_s + rho * np.sin(phi)), want, rtol=1e-14)


def ray(E, phi, rho):
    return E(rho * np.cos(phi), E.z_s + rho * np.sin(phi))


@pytest.mark.parametrize("phi", [0.1, 0.9, 1.0, 1.1, 1.3, 1.5, math.pi / 2])
def test_continuous_across_region_boundaries(E, phi):
    eps = 1e-9
    # Largest slope in rho: (E_sclera - E_cent) / (rho_mid - d_cent) <= 1 / 0.05 MPa/cm.
    for rho_b in (E.d_cent, float(E.rho_mid(phi))):
        jump = ray(E, phi, rho_b + eps) - ray(E, phi, rho_b - eps)
        assert abs(jump) <= 2 * eps / 0.05 + 1e-15


@pytest.mark.parametrize("phi_b", ["phi_05", "phi_07"])
def test_continuous_across_limbus_rays(E, phi_b):
    eps = 1e-9
    phi = getattr(E, phi_b)
    # Slope in phi: (E_sclera - E_cornea)/(phi_05 - phi_07) = 0.8/0.2013 rad.
    for rho in (float(E.rho_out(phi)) - 0.001, 1.12, 1.0):
        jump = ray(E, phi + eps, rho) - ray(E, phi - eps, rho)
        assert abs(jump) <= 2 * eps * 0.8 / (E.phi_05 - E.phi_07) + 1e-15


@pytest.mark.parametrize("phi", np.linspace(0.0, math.pi / 2, 13))
def test_monotone_in_rho_along_rays(E, phi):
    rho = np.linspace(0.0, float(E.rho_out(phi)), 2001)
    v = ray(E, phi, rho)
    assert np.all(np.diff(v) >= 0)
    assert v[0] == E.E_cent and v[-1] == E.E_out(phi)


def test_vectorized_and_broadcast(E):
    r = np.linspace(0, 1, 12).reshape(3, 4)
    v = E(r, -0.5)
    assert v.shape == (3, 4)
    assert v[1, 2] == E(float(r[1, 2]), -0.5)


def test_parameters_scale_the_field():
    F = HeterogeneousModulus(eye("average"), E_cornea=0.4, E_sclera_ratio=2.0, E_cent=1e-3)
    assert F(0.0, 0.0) == 0.4 and F(1.0, float(eye("average").h(1.0))) == 0.8 and F(0.3, -1.0) == 1e-3


def test_flat_sclera_is_rejected():
    with pytest.raises(ParameterError, match=r"eye\.R_s") as info:
        HeterogeneousModulus(eye("flat_sclera"))
    assert "E_eye" in str(info.value)


@pytest.mark.parametrize("kwargs, key", [
    (dict(E_cornea=0.0), "eye.heterogeneous.E_cornea"),
    (dict(E_cornea=float("nan")), "eye.heterogeneous.E_cornea"),
    (dict(E_sclera_ratio=-1.0), "eye.heterogeneous.sclera_ratio"),
    (dict(E_cent=0.0), "eye.heterogeneous.E_cent"),
    (dict(d_mid=0.0), "eye.heterogeneous.d_mid"),
    (dict(d_mid=0.4), "eye.heterogeneous.d_mid"),  # > smallest convex radius of curvature, 0.340 cm
    (dict(d_choroid=0.0), "eye.heterogeneous.d_choroid"),  # d_cent = 1.15 > min rho_mid = 1.142
])
def test_bad_parameters_name_the_key(kwargs, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        HeterogeneousModulus(eye("average"), **kwargs)


@pytest.mark.parametrize("r, z", [(-0.1, 0.0), (float("nan"), 0.0), (0.0, float("inf"))])
def test_bad_points(E, r, z):
    with pytest.raises(ParameterError, match=r"E_eye\(r, z\)"):
        E(r, z)


def test_modulus_figure_writes_png(tmp_path):
    from eyelens.plots.geometry import modulus_figure

    path = modulus_figure(eye("average"), tmp_path / "E.png", n_grid=150)
    assert path.stat().st_size > 10_000 and path.read_bytes()[:4] == b"\x89PNG"
