#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "lens_shape.hpp"
#include "surface.hpp"

using namespace eyelens;

// Finite differences of a Jet-valued function: a smooth function's derivatives agree with
// central differences to O(step^2); step 1e-5 gives ~1e-9 relative on these O(1..100) scales.
template <class F>
void expect_derivatives(F f, double x, double tol) {
    const double e = 1e-5;
    const Jet j = f(x), jp = f(x + e), jm = f(x - e);
    EXPECT_NEAR(j.d1, (jp.v - jm.v) / (2 * e), tol * (1 + std::fabs(j.d1)));
    EXPECT_NEAR(j.d2, (jp.d1 - jm.d1) / (2 * e), tol * (1 + std::fabs(j.d2)));
}

TEST(OcularSurface, DerivativesInEachPiece) {
    // Average-eye values (C2 mode, docs/derivations.md D1.3).
    OcularSurface s{0.639081, 0.527, 0.5, 0.7, {24.847, 502.197, 6003.215, -42.384, 545.984, -5108.169},
                    -1.313750, 1.2, 1.2};
    for (double r : {0.1, 0.3, 0.55, 0.62, 0.8, 1.0})
        expect_derivatives([&](double x) { return s.eval(x); }, r, 1e-6);
    EXPECT_TRUE(std::isinf(s.eval(1.2).d1));
}

TEST(EvenSpline, ReproducesCubicEvenPolynomialAndIsEven) {
    // An even cubic spline space contains 1 + x^2 exactly, so the LSQ fit is exact to round-off.
    std::vector<double> x, y;
    for (int i = 0; i <= 200; ++i) { x.push_back(0.005 * i); y.push_back(1 + 3 * std::pow(0.005 * i, 2)); }
    EvenSpline s = EvenSpline::fit(x, y, 0.04, 0.95);
    for (double t : {0.0, 0.013, 0.31, 0.77}) {
        const Jet j = s.eval(t);
        EXPECT_NEAR(j.v, 1 + 3 * t * t, 1e-12);
        EXPECT_NEAR(j.d1, 6 * t, 1e-10);
        EXPECT_NEAR(j.d2, 6, 1e-8);
    }
    EXPECT_EQ(s.eval(0.0).d1, 0.0);
    expect_derivatives([&](double t) { return s.eval(t); }, 0.123, 1e-6);
}

TEST(LensPosterior, DerivativesAndApexCurvature) {
    LensPosterior g{0.87, 0.809483, 0.7};
    EXPECT_NEAR(g.eval(0).d2, -1 / 0.87, 1e-14);
    for (double r : {0.1, 0.4, 0.7}) expect_derivatives([&](double x) { return g.eval(x); }, r, 1e-6);
    EXPECT_THROW(g.eval(0.9), std::domain_error);
}

TEST(Thickness, GaussianHitsMaxAndTabulatedIsClamped) {
    Thickness t = Thickness::gaussian(35e-4, 7.5e-4, 0.553, 0.05, 269e-4, 0.623, 0.025);
    EXPECT_NEAR(t.eval(0.623).v, 269e-4, 1e-15);
    expect_derivatives([&](double x) { return t.eval(x); }, 0.6, 1e-5);
    Thickness tab = Thickness::tabulated({0, 0.2, 0.4, 0.7}, {0.01, 0.012, 0.02, 0.011});
    EXPECT_NEAR(tab.eval(0).d1, 0.0, 1e-14);
    EXPECT_NEAR(tab.eval(0.4).v, 0.02, 1e-15);
}
