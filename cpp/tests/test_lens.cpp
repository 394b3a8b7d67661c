// Unit tests of the lens kernels (cpp/lens.cpp). The Python tests (tests/test_lens.py) compare
// with an independent scipy implementation and with the docs/derivations.md D16 tables; these check
// properties that hold exactly in the model, so they need no reference numbers beyond Sigma.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "errors.hpp"
#include "lens.hpp"
#include "test_eyes.hpp"

using namespace eyelens;
using eyelens::testing::c2_eye;

namespace {


LensPosterior lens_of(double K, double z) {
    const double R = 0.7, b = -z * z * K / (2 * z * K + R * R);
    return LensPosterior{K, b, R};
}

std::vector<double> grid(double R_lens, int n) {
    std::vector<double> s(n + 1);
    for (int i = 0; i <= n; ++i) s[i] = R_lens * i / n;
    return s;
}

struct Baseline : ::testing::Test {
    OcularSurface eye = c2_eye();
    Surface H{&eye, nullptr};
    LensPosterior g = lens_of(0.87, -0.363);
    Thickness tau = Thickness::constant(0.01);  // 100 um
    std::vector<double> s = grid(0.7, 700);     // the paper's 0.001 cm spacing
};

}  // namespace

LensOptions tight(double rtol = 1e-12) {
    LensOptions o;
    o.rtol = rtol;
    o.atol = 1e-20;  // pure relative control: T ~ 1e-6 cm at r0 (lens.hpp, atol)
    return o;
}

TEST_F(Baseline, SigmaMatchesNotes) {
    // docs/derivations.md D16.1 (independent DOP853 at rtol 1e-12) prints 1.0060004539: +-5e-11 of rounding,
    // plus our integration error at rtol 1e-12 (~1e-12, tests/test_lens.py convergence test).
    const LensSolution sol = solve_lens(H, g, tau, 0.1, 0.49, s, tight());
    EXPECT_NEAR(sol.Sigma, 1.0060004539, 6e-11);
    EXPECT_NEAR(sol.R_edge, 0.721441, 5e-7);  // docs/derivations.md D16.1, printed to 6 decimals
    // Brent stops once |T(R_lens)| <= rtol R_lens (lens.hpp, residual_tol) or the bracket is
    // below shoot_tol; either way the residual is below rtol R_lens.
    EXPECT_LE(std::fabs(sol.residual), 1e-12 * 0.7);
    EXPECT_GE(sol.shoot_iterations, 3);  // two bracket ends and at least one interior step
}

TEST_F(Baseline, SeriesStartMakesSigmaIndependentOfR0) {
    // docs/derivations.md D5.2: cubic start at r0 = 1e-3 agrees with r0 = 1e-6 to 1e-12 (rtol 1e-13 so that
    // the integration error does not mask the start-up error).
    LensOptions a = tight(1e-13), b = tight(1e-13);
    a.r0 = 1e-3;
    b.r0 = 1e-6;
    EXPECT_NEAR(solve_lens(H, g, tau, 0.1, 0.49, s, a).Sigma, solve_lens(H, g, tau, 0.1, 0.49, s, b).Sigma, 1e-12);
}

// Sigma(r0) - Sigma(r0 -> 0) for r0 = 0.02 and 0.01, relative to r0 = 1e-6.
std::pair<double, double> start_errors(const Surface& H, const LensPosterior& g, const Thickness& tau,
                                       const std::vector<double>& s) {
    LensOptions o = tight(1e-13);
    double S[3];
    const double r0s[3] = {0.02, 0.01, 1e-6};
    for (int k = 0; k < 3; ++k) {
        o.r0 = r0s[k];
        S[k] = solve_lens(H, g, tau, 0.1, 0.49, s, o).Sigma;
    }
    return {S[0] - S[2], S[1] - S[2]};
}

TEST_F(Baseline, SeriesErrorHasTheExpectedOrder) {
    // With tau'(0) = 0 the series leaves an O(r^5) state error (odd terms only), i.e. Sigma is
    // off by O(r0^4): halving r0 divides it by 16. The measured errors (7.8e-9, 4.9e-10) are far
    // above the integration noise (~1e-13), so the ratio is clean to a few per cent.
    const auto [e1, e2] = start_errors(H, g, tau, s);
    EXPECT_NEAR(e1 / e2, 16.0, 1.5);
}

TEST_F(Baseline, SeriesWithThicknessSlopeAtApex) {
    // A Gaussian bump centred at r = 0.1 has t1 = tau'(0)/tau(0) = 4.2 /cm. With the t1 terms of
    // the series the state error is O(r^4), so Sigma is off by O(r0^3): ratio 8. Without them
    // (R2 = T2 = 0 or a wrong R3) it would be O(r0) or O(r0^2): ratio 2 or 4.
    Thickness bump = Thickness::gaussian(0.005, 0.004, 0.1, 0.08, 0.02, 0.6, 0.05);
    ASSERT_GT(bump.eval(0).d1 / bump.eval(0).v, 4.0);
    const auto [e1, e2] = start_errors(H, g, bump, s);
    EXPECT_NEAR(e1 / e2, 8.0, 0.8);
}

TEST_F(Baseline, EdgePressureClosedFormAgreesWithFormula) {
    // docs/derivations.md D7.3: at T(R_lens) = 0 the exact formula reduces to the closed form. The terms that
    // the closed form drops are each ~ C tau |T| / R_lens^2, so they differ by a few times that.
    const LensSolution sol = solve_lens(H, g, tau, 0.1, 0.49, s, tight());
    const double C = 0.1 / (1 - 0.49 * 0.49);
    EXPECT_NEAR(sol.p.back(), sol.p_edge, 10 * C * 0.01 * std::fabs(sol.residual) / (0.7 * 0.7) + 1e-20);
    EXPECT_NEAR(sol.p_edge, 2.6707e-5, 0.00005e-5);  // docs/derivations.md D7.3, C2 mode, 5 digits
    // The apex closed form continues the exact formula: p(r) - p(0) = O(r^2), ~1e-4 relative at
    // the first grid point r = 0.001 (curvature scale ~0.1 cm).
    EXPECT_NEAR(sol.p[1], sol.p0, 1e-3 * sol.p0);
    EXPECT_NEAR(sol.p0, 3.0363e-5, 0.00005e-5);  // docs/derivations.md D7.2, 5 digits
}

TEST_F(Baseline, VerticalEquilibrium) {
    // docs/derivations.md D7.4: int_0^{R_e} p R dR = -[R s N]_0^{R_e} = 0 exactly. The trapezoid rule in R on
    // the grid has an O(h^2) error, so halving h must cut the integral by ~4 (C2 mode: p is
    // continuous; the limbus junctions only put kinks in p).
    auto moment = [&](int n) {
        const LensSolution sol = solve_lens(H, g, tau, 0.1, 0.49, grid(0.7, n));
        double I = 0, Iabs = 0;
        for (size_t i = 1; i < sol.p.size(); ++i) {
            const double dR = sol.R[i] - sol.R[i - 1];
            I += 0.5 * dR * (sol.p[i] * sol.R[i] + sol.p[i - 1] * sol.R[i - 1]);
            Iabs += 0.5 * dR * (std::fabs(sol.p[i]) * sol.R[i] + std::fabs(sol.p[i - 1]) * sol.R[i - 1]);
        }
        return std::make_pair(I, Iabs);
    };
    const auto [I1, A1] = moment(700);
    const auto [I2, A2] = moment(1400);
    EXPECT_LT(std::fabs(I1) / A1, 2.1e-4);  // docs/derivations.md D7.4 bound for the 0.001 grid
    const double ratio = I1 / I2;
    EXPECT_GT(ratio, 3.5);  // second order: 4 up to higher-order terms
    EXPECT_LT(ratio, 4.5);
}

TEST_F(Baseline, PressureScalesWithModulusShapeDoesNot) {
    // docs/derivations.md D4.2: the ODEs contain no E_lens, so R and T are identical; p is linear in E_lens.
    const LensSolution a = solve_lens(H, g, tau, 0.1, 0.49, s);
    const LensSolution b = solve_lens(H, g, tau, 2.5, 0.49, s);
    EXPECT_EQ(a.Sigma, b.Sigma);
    for (size_t i = 0; i < s.size(); i += 50) {
        EXPECT_EQ(a.R[i], b.R[i]);
        EXPECT_EQ(a.T[i], b.T[i]);
        EXPECT_NEAR(b.p[i], 25 * a.p[i], 1e-13 * 25 * 4e-5);  // round-off of the product only
    }
}

TEST_F(Baseline, FiniteDifferencePressureIsClose) {
    // docs/derivations.md D7.1: on the 0.001 grid the FD p agrees with the exact p to 3.2e-3 of max|p| in C2 mode.
    const LensSolution sol = solve_lens(H, g, tau, 0.1, 0.49, s);
    double pmax = 0, dmax = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        pmax = std::max(pmax, std::fabs(sol.p[i]));
        dmax = std::max(dmax, std::fabs(sol.p[i] - sol.p_fd[i]));
    }
    EXPECT_LT(dmax / pmax, 3.3e-3);
}

TEST_F(Baseline, OutputsAtGridAreDenseOutputOfOneIntegration) {
    // The final integration must reproduce the converged shot: output points do not alter the
    // step sequence, so T(R_lens) equals the Brent residual exactly.
    const LensSolution sol = solve_lens(H, g, tau, 0.1, 0.49, s);
    const LensShot shot = shoot_lens(H, g, tau, 0.49, sol.Sigma, {});
    EXPECT_EQ(shot.end, ShotEnd::Reached);
    EXPECT_EQ(shot.F, sol.residual);
}

TEST_F(Baseline, GuardsGiveSignedShots) {
    // Sigma = 3 stretches the lens edge past R_eye = 1.2 (R ~ 3 r); Sigma = 0.2 compresses it
    // until R' = 0. Neither may evaluate H outside its domain.
    EXPECT_EQ(shoot_lens(H, g, tau, 0.49, 3.0, {}).end, ShotEnd::LeftSurface);
    const LensShot folded = shoot_lens(H, g, tau, 0.49, 0.2, {});
    EXPECT_EQ(folded.end, ShotEnd::Folded);
    EXPECT_LT(folded.r_end, 0.7);
}

TEST(LensFailure, LensBeyondTheFlatScleraLeavesTheSurface) {
    // On the flat sclera the modelled surface ends at R_eye = 1.2 with a finite slope. A lens of
    // radius 1.1 reaches it before T(R_lens) = 0 for every Sigma that does not leave T < 0, so F
    // changes sign only across the domain edge: that must be reported, not returned as a root.
    OcularSurface eye = c2_eye(0.775, 0.32, 4.31);
    Surface H{&eye, nullptr};
    const double R = 1.1, K = 0.87, z = -0.8, b = -z * z * K / (2 * z * K + R * R);
    LensPosterior g{K, b, R};
    Thickness tau = Thickness::constant(0.01);
    try {
        solve_lens(H, g, tau, 0.1, 0.49, grid(R, 100));
        FAIL() << "expected SolverFailure";
    } catch (const SolverFailure& e) {
        EXPECT_EQ(e.kind, "surface_domain") << e.what();
        EXPECT_EQ(std::string(e.what()).rfind("surface_domain: ", 0), 0u) << e.what();
    }
}

TEST(LensFailure, NoBracketIsNoRoot) {
    // A steep lens (K = 0.5) conforms at Sigma = 0.932, outside [0.95, 1.05]; with no bracket
    // expansion allowed the solver must say that F keeps one sign, with the numbers.
    OcularSurface eye = c2_eye();
    Surface H{&eye, nullptr};
    LensPosterior g = lens_of(0.5, -0.9);
    Thickness tau = Thickness::constant(0.01);
    LensOptions o;
    o.max_bracket_expansions = 0;
    try {
        solve_lens(H, g, tau, 0.1, 0.49, grid(0.7, 100), o);
        FAIL() << "expected SolverFailure";
    } catch (const SolverFailure& e) {
        EXPECT_EQ(e.kind, "no_root") << e.what();
        EXPECT_NE(std::string(e.what()).find("F(0.95)"), std::string::npos) << e.what();
    }
    o.max_bracket_expansions = 6;  // and with expansion it is found
    EXPECT_NEAR(solve_lens(H, g, tau, 0.1, 0.49, grid(0.7, 100), o).Sigma, 0.932, 1e-3);
}

TEST(LensInput, BadGridAndOptionsAreRejected) {
    OcularSurface eye = c2_eye();
    Surface H{&eye, nullptr};
    LensPosterior g = lens_of(0.87, -0.363);
    Thickness tau = Thickness::constant(0.01);
    EXPECT_THROW(solve_lens(H, g, tau, 0.1, 0.49, {0.0, 0.3, 0.6}), std::invalid_argument);  // ends early
    EXPECT_THROW(solve_lens(H, g, tau, 0.1, 0.49, {0.1, 0.3, 0.7}), std::invalid_argument);  // starts late
    EXPECT_THROW(solve_lens(H, g, tau, 0.1, 0.49, {0.0, 0.5, 0.3, 0.7}), std::invalid_argument);
    EXPECT_THROW(solve_lens(H, g, tau, 0.1, 0.5, grid(0.7, 10)), std::invalid_argument);
    EXPECT_THROW(solve_lens(H, g, tau, -1.0, 0.49, grid(0.7, 10)), std::invalid_argument);
    LensOptions o;
    o.rtol = 0;
    EXPECT_THROW(solve_lens(H, g, tau, 0.1, 0.49, grid(0.7, 10), o), std::invalid_argument);
}
