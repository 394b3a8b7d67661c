// The staggered lens-eye iteration on a small eye: every relaxation reaches the same fixed
// point, the safeguarded ones reach it for a lens 1000 x stiffer than the eye where the plain
// iteration breaks down, and failures say why with their residual history.
//
// The eye is the paper's average ocular surface over 0 <= r <= 0.95 cm, cut off by a free
// vertical side there and a bottom at z = -1 (a mapped structured P2 mesh: the real domain ends
// in a wedge at R_eye that a mapped square cannot mesh). The lens sees the same surface, so the
// coupling is the real one; only the eye's far field differs.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "coupling.hpp"
#include "errors.hpp"
#include "test_eyes.hpp"

using namespace eyelens;
using eyelens::testing::c2_eye;

namespace {


// P2 mesh of {0 <= r <= r_max, z_b <= z <= h(r)}: (s, t) in [0,1]^2 -> (r_max s, z_b + t (h - z_b)),
// Every node goes through the map, so the top edges follow h exactly at their three nodes.
// graded: r = r_max s^2 (nodes bunched at the axis, sparse at r_max).
P2Mesh eye_mesh(const OcularSurface& h, int ns, int nt, double r_max = 0.95, double z_b = -1.0, bool graded = false) {
    const int mi = 2 * ns + 1, mj = 2 * nt + 1;
    auto id = [&](int i, int j) { return j * mi + i; };
    P2Mesh mesh;
    mesh.points.resize(mi * mj, 2);
    for (int j = 0; j < mj; ++j)
        for (int i = 0; i < mi; ++i) {
            const double sr = i / (mi - 1.0), r = r_max * (graded ? sr * sr : sr), t = j / (mj - 1.0);
            mesh.points.row(id(i, j)) << r, z_b + t * (h.h(r) - z_b);
        }
    eyelens::testing::add_structured_triangles(mesh, ns, nt);
    for (int i = 0; i < ns; ++i) mesh.surface_edges.push_back({id(2 * i, mj - 1), id(2 * i + 2, mj - 1), id(2 * i + 1, mj - 1)});
    for (int j = 0; j < mj; ++j) mesh.axis_nodes.push_back(id(0, j));
    for (int i = 0; i < mi; ++i) mesh.bottom_nodes.push_back(id(i, 0));
    return mesh;
}

std::vector<double> grid(double R_lens, int n) {
    std::vector<double> s(n + 1);
    for (int i = 0; i <= n; ++i) s[i] = R_lens * i / n;
    return s;
}

double max_norm(const Eigen::MatrixX2d& u) { return u.rowwise().norm().maxCoeff(); }

struct Coupling : ::testing::Test {
    OcularSurface h = c2_eye();
    EyeSolver eye{eye_mesh(h, 48, 8), 0.49, 6};
    LensPosterior g{0.87, 0.809483, 0.7};  // the average lens (docs/derivations.md D2: b from K, z_lens, R_lens)
    Thickness tau = Thickness::constant(0.01);  // 100 um
    std::vector<double> s = grid(0.7, 350);
    LensOptions lens_opt;

    Coupling() { eye.set_modulus(0.2); }

    CoupledSolution run(const std::string& relaxation, double E_lens, double eps = 1e-8, int max_it = 100) {
        CouplingOptions opt;
        opt.relaxation = relaxation_from_name(relaxation).value();
        opt.eps = eps;
        opt.max_iterations = max_it;
        return solve_coupled(eye, h, g, tau, E_lens, 0.49, s, lens_opt, opt);
    }
};

}  // namespace

TEST_F(Coupling, EveryRelaxationReachesTheSameFixedPoint) {
    const CoupledSolution ref = run("none", 0.1);
    ASSERT_TRUE(ref.converged) << ref.stop_reason;
    EXPECT_LE(ref.iterations, 10);  // the paper: 4-10 iterations at E = 1/2 (eps 1e-6; here 1e-8)
    for (const char* m : {"fixed", "aitken", "anderson"}) {
        const CoupledSolution sol = run(m, 0.1);
        ASSERT_TRUE(sol.converged) << m << ": " << sol.stop_reason;
        // Both stop with a residual below 1e-8 |u|; the contraction factor at E = 1/2 is ~0.1
        // (the plain iteration gains a digit per step), so they agree to ~1e-8: 1e-6 is safe.
        EXPECT_LT(max_norm(sol.u - ref.u), 1e-6 * max_norm(ref.u)) << m;
        EXPECT_NEAR(sol.lens.Sigma, ref.lens.Sigma, 1e-9) << m;
    }
}

TEST_F(Coupling, StiffLensConvergesWithAndersonAndFailsClearlyWithout) {
    const CoupledSolution plain = run("none", 200.0, 1e-6);  // E = 1000
    EXPECT_FALSE(plain.converged);
    EXPECT_NE(plain.stop_reason.find("relative change max(du, dp) by iteration"), std::string::npos)
        << plain.stop_reason;
    const CoupledSolution acc = run("anderson", 200.0, 1e-6);
    ASSERT_TRUE(acc.converged) << acc.stop_reason;
    EXPECT_LE(acc.iterations, 60);
    EXPECT_TRUE(acc.u.allFinite());
    // A fixed point: the spline of the returned u (the eye's answer to the last lens) is the
    // surface that lens was solved on, up to the stopping tolerance (1e-6 relative change of u;
    // the spline fit is linear in delta and delta is ~u here, so 1e-4 leaves a margin of 100
    // for the fit's conditioning).
    const SurfaceMap m = surface_map(eye, h, acc.u);
    const EvenSpline d = EvenSpline::fit(m.R, m.delta, 0.04, 0.95);
    const auto &c1 = d.coefficients(), &c0 = acc.delta.coefficients();
    ASSERT_EQ(c1.size(), c0.size());
    double diff = 0, size = 0;
    for (size_t j = 0; j < c0.size(); ++j) {
        diff = std::max(diff, std::fabs(c1[j] - c0[j]));
        size = std::max(size, std::fabs(c0[j]));
    }
    EXPECT_LT(diff, 1e-4 * size);
    // The history has one entry per iteration (from n = 2 for the changes).
    EXPECT_EQ(acc.history.du.size(), static_cast<size_t>(acc.iterations - 1));
    EXPECT_EQ(acc.history.omega.size(), static_cast<size_t>(acc.iterations));
}

TEST_F(Coupling, ConcurrentRunsOnViewsOfOneEyeEqualSerialRuns) {
    const double moduli[] = {0.2, 2.0, 0.2, 2.0};
    CouplingOptions opt;
    opt.eps = 1e-8;
    std::vector<CoupledSolution> serial;
    for (double E : moduli) serial.push_back(solve_coupled(*eye.at_modulus(E), h, g, tau, 0.1, 0.49, s, lens_opt, opt));
    std::vector<CoupledSolution> got(4);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
        threads.emplace_back([&, t] {
            const auto view = eye.at_modulus(moduli[t]);
            got[t] = solve_coupled(*view, h, g, tau, 0.1, 0.49, s, lens_opt, opt);
        });
    for (auto& th : threads) th.join();
    for (int t = 0; t < 4; ++t) {
        ASSERT_TRUE(got[t].converged) << got[t].stop_reason;
        EXPECT_TRUE(got[t].u == serial[t].u) << "thread " << t;
        EXPECT_EQ(got[t].lens.p, serial[t].lens.p) << "thread " << t;
        EXPECT_EQ(got[t].iterations, serial[t].iterations);
    }
    EXPECT_FALSE(got[0].u == got[1].u);  // the moduli differ, so must the answers
}

TEST_F(Coupling, IterationLimitReportsTheResidualHistory) {
    const CoupledSolution sol = run("anderson", 200.0, 1e-6, 4);
    EXPECT_FALSE(sol.converged);
    EXPECT_EQ(sol.stop_reason.rfind("max_iterations", 0), 0u) << sol.stop_reason;
    for (const char* part : {"n = 2:", "n = 3:", "n = 4:", "(min "})
        EXPECT_NE(sol.stop_reason.find(part), std::string::npos) << part << " in " << sol.stop_reason;
}

TEST_F(Coupling, MeshTooCoarseForTheSplineIsAMeshFailure) {
    EyeSolver coarse(eye_mesh(h, 6, 2), 0.49, 6);  // 13 surface nodes, 26 spline coefficients
    coarse.set_modulus(0.2);
    try {
        solve_coupled(coarse, h, g, tau, 0.1, 0.49, s, lens_opt, CouplingOptions{});
        FAIL() << "expected SolverFailure";
    } catch (const SolverFailure& e) {
        EXPECT_EQ(e.kind, "mesh");
        EXPECT_EQ(std::string(e.what()).rfind("mesh: 13 surface nodes on [0, 0.96] cm", 0), 0u) << e.what();
    }
}

TEST_F(Coupling, SurfaceNodesFartherApartThanTheKnotsAreAMeshFailure) {
    // 41 surface nodes (enough for 26 coefficients) but 0.047 cm apart next to r = 0.95.
    EyeSolver graded(eye_mesh(h, 20, 4, 0.95, -1.0, true), 0.49, 6);
    graded.set_modulus(0.2);
    try {
        solve_coupled(graded, h, g, tau, 0.1, 0.49, s, lens_opt, CouplingOptions{});
        FAIL() << "expected SolverFailure";
    } catch (const SolverFailure& e) {
        EXPECT_EQ(e.kind, "mesh");
        EXPECT_NE(std::string(e.what()).find("farther than the knot spacing 0.04 cm"), std::string::npos) << e.what();
    }
    CouplingOptions wide;
    wide.knot_spacing = 0.05;  // the same mesh with knots wider than its gaps is accepted
    EXPECT_TRUE(solve_coupled(graded, h, g, tau, 0.1, 0.49, s, lens_opt, wide).converged);
}

TEST_F(Coupling, BadOptionsThrow) {
    EXPECT_FALSE(relaxation_from_name("newton").has_value());
    EXPECT_EQ(relaxation_names(), "none, fixed, aitken, anderson");
    for (const char* m : {"none", "fixed", "aitken", "anderson"})
        EXPECT_STREQ(relaxation_name(relaxation_from_name(m).value()), m);
    CouplingOptions opt;
    opt.relaxation = static_cast<RelaxationMethod>(7);
    EXPECT_THROW(solve_coupled(eye, h, g, tau, 0.1, 0.49, s, lens_opt, opt), std::invalid_argument);
    opt.relaxation = RelaxationMethod::Fixed;
    for (double omega : {0.0, -1.0, 2.5, double(NAN)}) {
        opt.omega = omega;
        EXPECT_THROW(solve_coupled(eye, h, g, tau, 0.1, 0.49, s, lens_opt, opt), std::invalid_argument) << omega;
    }
}

// omega's range is (0, 2] for every method (docs/scene.md): over-relaxation for fixed, Aitken's
// first factor, and for Anderson a mixing factor capped at 1. The Anderson mixer (beta <= 1) is
// only built for Anderson, so omega = 1.5 must not be refused for the others.
TEST_F(Coupling, OmegaAboveOneIsAcceptedByEveryMethod) {
    const CoupledSolution ref = run("none", 0.1);
    ASSERT_TRUE(ref.converged) << ref.stop_reason;
    for (const char* m : {"none", "fixed", "aitken", "anderson"}) {
        CouplingOptions opt;
        opt.relaxation = relaxation_from_name(m).value();
        opt.omega = 1.5;
        opt.eps = 1e-8;
        CoupledSolution sol;
        ASSERT_NO_THROW(sol = solve_coupled(eye, h, g, tau, 0.1, 0.49, s, lens_opt, opt)) << m;
        ASSERT_TRUE(sol.converged) << m << ": " << sol.stop_reason;
        EXPECT_LT(max_norm(sol.u - ref.u), 1e-6 * max_norm(ref.u)) << m;
    }
    // Anderson's mixing is capped at 1: omega = 1.5 and 1 are the same iteration.
    CouplingOptions a;
    a.relaxation = RelaxationMethod::Anderson;
    a.eps = 1e-8;
    const CoupledSolution one = solve_coupled(eye, h, g, tau, 0.1, 0.49, s, lens_opt, a);
    a.omega = 1.5;
    const CoupledSolution capped = solve_coupled(eye, h, g, tau, 0.1, 0.49, s, lens_opt, a);
    EXPECT_TRUE(one.u == capped.u);
    EXPECT_EQ(one.iterations, capped.iterations);
}
