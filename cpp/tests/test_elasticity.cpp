// Axisymmetric P2 elasticity: quadrature, element, patch tests, load integration, stress
// recovery and point location, on structured meshes built here (straight and curved).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <thread>
#include <vector>

#include "elasticity.hpp"
#include "errors.hpp"
#include "p2_element.hpp"
#include "point_locator.hpp"
#include "quadrature.hpp"
#include "stress.hpp"
#include "test_eyes.hpp"

using namespace eyelens;

namespace {

double factorial(int n) { return n <= 1 ? 1.0 : n * factorial(n - 1); }

enum class Layout {
    Square,   // axis s = 0, bottom t = 0, Gamma_out on s = 1 and t = 1
    Annulus,  // axis s = 0, bottom s = 1, Gamma_out on both arcs t = 0 and t = 1
};

// Structured P2 mesh of the parameter square [0,1]^2 mapped by phi; every node (mid nodes
// included) goes through phi, so a nonlinear phi gives curved isoparametric elements.
P2Mesh square_mesh(int n, const std::function<Eigen::Vector2d(double, double)>& phi, Layout layout = Layout::Square) {
    const int m = 2 * n + 1;  // nodes per side of the half-step grid
    auto id = [&](int i, int j) { return j * m + i; };
    P2Mesh mesh;
    mesh.points.resize(m * m, 2);
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) mesh.points.row(id(i, j)) = phi(i / (m - 1.0), j / (m - 1.0)).transpose();
    eyelens::testing::add_structured_triangles(mesh, n, n);
    auto side_t = [&](int j) {  // edges along t = const
        for (int k = 0; k < n; ++k) mesh.surface_edges.push_back({id(2 * k, j), id(2 * k + 2, j), id(2 * k + 1, j)});
    };
    for (int k = 0; k < m; ++k) mesh.axis_nodes.push_back(id(0, k));
    if (layout == Layout::Square) {
        for (int k = 0; k < m; ++k) mesh.bottom_nodes.push_back(id(k, 0));
        side_t(m - 1);
        for (int k = 0; k < n; ++k)
            mesh.surface_edges.push_back({id(m - 1, 2 * k), id(m - 1, 2 * k + 2), id(m - 1, 2 * k + 1)});
    } else {
        for (int k = 0; k < m; ++k) mesh.bottom_nodes.push_back(id(m - 1, k));
        side_t(0);
        side_t(m - 1);
    }
    return mesh;
}

// Smooth map keeping the axis (r = 0) and the bottom (z = 0) in place.
Eigen::Vector2d curved(double s, double t) {
    return {s * (1 + 0.15 * t * std::sin(2 * s)), t * (0.8 + 0.2 * std::cos(1.5 * s))};
}
Eigen::Vector2d straight(double s, double t) { return {s, t}; }
// Quarter annulus 0.5 <= rho <= 1 (Layout::Annulus): s = 0 on the axis, s = 1 on the bottom.
Eigen::Vector2d annulus(double s, double t) {
    const double rho = 0.5 + 0.5 * t, phi = (1 - s) * M_PI / 2;
    return {rho * std::cos(phi), rho * std::sin(phi)};
}
P2Mesh mesh_of(Eigen::Vector2d (*phi)(double, double), int n) {
    return square_mesh(n, phi, phi == annulus ? Layout::Annulus : Layout::Square);
}

double max_abs(const Eigen::MatrixXd& A) { return A.cwiseAbs().maxCoeff(); }

Eigen::VectorXd uniform_load(const EyeSolver& eye, double P) { return eye.pressure_load({0.0}, {P}, INFINITY); }

}  // namespace

TEST(Quadrature, TriangleRulesExactUpToTheirDegreeWithInteriorPoints) {
    for (int d : {4, 5, 6, 8}) {
        const TriangleRule& q = triangle_rule(d);
        EXPECT_EQ(q.degree, d);
        for (size_t k = 0; k < q.w.size(); ++k) {
            EXPECT_GT(q.w[k], 0);
            // Strictly inside: every barycentric coordinate positive (no point on r = 0).
            EXPECT_GT(std::min({q.xi[k][0], q.xi[k][1], 1 - q.xi[k][0] - q.xi[k][1]}), 1e-3);
        }
        for (int i = 0; i <= d; ++i)
            for (int j = 0; i + j <= d; ++j) {
                double s = 0;
                for (size_t k = 0; k < q.w.size(); ++k) s += q.w[k] * std::pow(q.xi[k][0], i) * std::pow(q.xi[k][1], j);
                // Exact moments are >= 1/(d+2)! ~ 2.5e-8; 2e-16 is a few ulps of the O(1) sums.
                EXPECT_NEAR(s, factorial(i) * factorial(j) / factorial(i + j + 2), 2e-16) << d << " " << i << " " << j;
            }
    }
    EXPECT_THROW(triangle_rule(3), std::invalid_argument);
}

TEST(Quadrature, GaussLegendreExactForDegree2nMinus1) {
    for (int n = 1; n <= 8; ++n) {
        const LineRule g = gauss_legendre(n);
        for (int k = 0; k <= 2 * n - 1; ++k) {
            double s = 0;
            for (int i = 0; i < n; ++i) s += g.w[i] * std::pow(g.t[i], k);
            EXPECT_NEAR(s, 1.0 / (k + 1), 1e-15) << n << " " << k;
        }
    }
}

TEST(P2Element, KroneckerPartitionOfUnityAndDerivatives) {
    const double nodes[6][2] = {{0, 0}, {1, 0}, {0, 1}, {0.5, 0}, {0.5, 0.5}, {0, 0.5}};
    for (int a = 0; a < 6; ++a) {
        const p2::Shape s = p2::shape(nodes[a][0], nodes[a][1]);
        for (int b = 0; b < 6; ++b) EXPECT_NEAR(s.N(b), a == b ? 1 : 0, 1e-15);
    }
    const p2::Shape s = p2::shape(0.23, 0.41);
    EXPECT_NEAR(s.N.sum(), 1, 1e-15);
    EXPECT_NEAR(s.dN.col(0).sum(), 0, 1e-14);
    EXPECT_NEAR(s.dN.col(1).sum(), 0, 1e-14);
    // Derivatives against central differences (O(h^2) = 1e-12 for the quadratic N: exact).
    const double h = 1e-6;
    const p2::Shape px = p2::shape(0.23 + h, 0.41), mx = p2::shape(0.23 - h, 0.41);
    const p2::Shape py = p2::shape(0.23, 0.41 + h), my = p2::shape(0.23, 0.41 - h);
    for (int a = 0; a < 6; ++a) {
        EXPECT_NEAR(s.dN(a, 0), (px.N(a) - mx.N(a)) / (2 * h), 1e-9);
        EXPECT_NEAR(s.dN(a, 1), (py.N(a) - my.N(a)) / (2 * h), 1e-9);
    }
}

// Uniform pressure on all of Gamma_out: exact solution u = eps0 (r, z - z_b) (docs/derivations.md D8.6),
// reproduced to round-off because it lies in the isoparametric P2 space and the rules are
// exact for the polynomial part of the patch-test integrands.
TEST(EyeSolver, HydrostaticPatchTestOnStraightCurvedAndAnnulusMeshes) {
    const double P = 2.5e-5, E = 0.2;
    for (auto phi : {straight, curved, annulus})
        for (double nu : {0.0, 0.3, 0.49})
            for (int deg : {4, 5, 6, 8}) {
                EyeSolver eye(mesh_of(phi, 5), nu, deg);
                eye.set_modulus(E);
                const Eigen::MatrixX2d u = eye.solve(uniform_load(eye, P));
                const double eps0 = -P * (1 - 2 * nu) / E;
                const Eigen::MatrixX2d exact = eps0 * eye.mesh().points;  // z_b = 0
                // Round-off of a solve with condition ~1e5 (nu = 0.49) on 1e-4 values.
                EXPECT_LT(max_abs(u - exact), 1e-11 * max_abs(exact)) << nu << " " << deg;
                // Recovered stress is hydrostatic -P (constants are in the P1 space).
                Eigen::MatrixXd S = recover_stresses(eye, u);
                S.leftCols(3).array() += P;
                EXPECT_LT(max_abs(S), 1e-10 * P) << nu << " " << deg;
            }
}

// CHOLMOD's method changes at kSimplicialBelowDofs: both sides reproduce the patch test.
TEST(EyeSolver, SimplicialBelowAndSupernodalAboveTheThresholdBothExact) {
    const double P = 2.5e-5, E = 0.2, nu = 0.45;
    bool seen[2] = {false, false};
    for (int n : {34, 36}) {  // 9,384 and 10,512 free dofs
        EyeSolver eye(mesh_of(curved, n), nu);
        eye.set_modulus(E);
        EXPECT_EQ(eye.simplicial(), eye.n_dofs() < EyeSolver::kSimplicialBelowDofs);
        seen[eye.simplicial()] = true;
        const Eigen::MatrixX2d u = eye.solve(uniform_load(eye, P));
        const Eigen::MatrixX2d exact = (-P * (1 - 2 * nu) / E) * eye.mesh().points;
        // Round-off of a solve with ~1e4 unknowns on 1e-5 values (as the patch test above).
        EXPECT_LT(max_abs(u - exact), 1e-11 * max_abs(exact)) << n;
    }
    EXPECT_TRUE(seen[0] && seen[1]);
}

TEST(EyeSolver, MatrixSymmetricPositiveDefiniteAndScaledByE) {
    EyeSolver eye(square_mesh(4, curved), 0.49);
    eye.set_modulus(0.7);
    const Eigen::SparseMatrix<double> K = eye.assembled_matrix();
    const Eigen::MatrixXd Kd(K);
    // Element matrices are summed as computed (not symmetrized): asymmetry is round-off only.
    EXPECT_LT(max_abs(Kd - Kd.transpose()), 1e-14 * max_abs(Kd));
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Kd);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0);
    EXPECT_EQ(eye.n_dofs(), K.rows());
    // Homogeneous E rescales the solution without refactorizing.
    const Eigen::VectorXd f = uniform_load(eye, 1e-5);
    const Eigen::MatrixX2d u07 = eye.solve(f);
    eye.set_modulus(1.4);
    const Eigen::MatrixX2d u14 = eye.solve(f);
    EXPECT_LT(max_abs(u07 - 2 * u14), 1e-15 * max_abs(u07));
}

TEST(EyeSolver, ConstantModulusFieldEqualsHomogeneous) {
    EyeSolver eye(square_mesh(4, curved), 0.45);
    eye.set_modulus(0.3);
    // A non-uniform load (pressure varying with r and cut inside an edge).
    const Eigen::VectorXd f = eye.pressure_load({0.0, 0.4, 1.0}, {1e-5, -2e-5, 3e-5}, 0.77);
    const Eigen::MatrixX2d uh = eye.solve(f);
    eye.set_modulus_field(Eigen::VectorXd::Constant(eye.quadrature_points().rows(), 0.3));
    const Eigen::MatrixX2d uf = eye.solve(f);
    EXPECT_LT(max_abs(uh - uf), 1e-12 * max_abs(uh));  // two factorizations: round-off only
    eye.set_modulus(0.3);                               // back to the unit matrix
    EXPECT_LT(max_abs(uh - eye.solve(f)), 1e-12 * max_abs(uh));
}

TEST(EyeSolver, AtModulusSharesTheFactorizationAndKeepsItsOwnModulus) {
    EyeSolver eye(square_mesh(4, curved), 0.45);
    const Eigen::VectorXd f = eye.pressure_load({0.0, 0.4, 1.0}, {1e-5, -2e-5, 3e-5}, 0.77);
    eye.set_modulus(2.0);
    const Eigen::MatrixX2d u2 = eye.solve(f);
    const auto view = eye.at_modulus(2.0);
    eye.set_modulus(0.5);  // the parent's modulus is its own
    EXPECT_EQ(view->modulus(), 2.0);
    EXPECT_TRUE(view->solve(f) == u2);  // bit for bit: the same factor, the same division
    EXPECT_TRUE(view->modulus_at_quadrature().isConstant(2.0));
    const Eigen::MatrixXd K2(view->assembled_matrix()), K05(eye.assembled_matrix());
    EXPECT_TRUE(K2 == 4 * K05);
    // A field on the parent gives it its own matrix; the view still solves at 2.0.
    eye.set_modulus_field(Eigen::VectorXd::Constant(eye.quadrature_points().rows(), 0.3));
    EXPECT_TRUE(view->homogeneous());
    EXPECT_TRUE(view->solve(f) == u2);
    EXPECT_THROW(eye.at_modulus(1.0), std::logic_error);
    EXPECT_THROW(view->at_modulus(0.0), std::invalid_argument);
    // And a view of a view changes nothing either.
    EXPECT_TRUE(view->at_modulus(4.0)->solve(f) == 0.5 * u2);
}

TEST(EyeSolver, ConcurrentSolvesOnOneFactorizationEqualSerialOnes) {
    EyeSolver eye(square_mesh(6, curved), 0.45);
    const double moduli[] = {0.2, 2.0, 0.7, 5.0};
    std::vector<Eigen::VectorXd> loads;
    for (int k = 0; k < 8; ++k) loads.push_back(eye.pressure_load({0.0, 0.5}, {1e-5 * (k + 1), -1e-5}, 0.3 + 0.08 * k));
    std::vector<std::unique_ptr<EyeSolver>> views;
    for (double E : moduli) views.push_back(eye.at_modulus(E));
    // The threads start before anything is factorized: the first solves race to factorize.
    std::vector<std::vector<Eigen::MatrixX2d>> got(views.size());
    std::vector<std::thread> threads;
    for (size_t t = 0; t < views.size(); ++t)
        threads.emplace_back([&, t] {
            for (int rep = 0; rep < 20; ++rep)
                for (const auto& f : loads) got[t].push_back(views[t]->solve(f));
        });
    for (auto& th : threads) th.join();
    for (size_t t = 0; t < views.size(); ++t) {
        EyeSolver serial(square_mesh(6, curved), 0.45);
        serial.set_modulus(moduli[t]);
        for (size_t k = 0; k < got[t].size(); ++k)
            ASSERT_TRUE(got[t][k] == serial.solve(loads[k % loads.size()])) << "thread " << t << ", solve " << k;
    }
}

// n ds = dr along Gamma_out z = h(r) (n_z ds = dr/dt dt for any parametrization), so the
// vertical resultant of the load is -int_0^r_cut P r dr whatever the curved geometry, if every
// piece (split at the jump and at the samples) is integrated exactly.
TEST(PressureLoad, VerticalResultantExactWithJumpAndSamplesInsideEdges) {
    EyeSolver eye(square_mesh(6, curved), 0.3);
    const std::vector<double> r = {0.0, 0.137, 0.29, 0.61}, P = {3e-5, 1e-5, -4e-5, 2e-5};
    // Top side r in [0, 1.x]; the cut 0.5 + 1/7 is not a node.
    for (double r_cut : {0.5 + 1.0 / 7, 0.83, 0.05}) {
        const Eigen::VectorXd f = eye.pressure_load(r, P, r_cut);
        double Fz = 0;
        for (Eigen::Index k = 1; k < f.size(); k += 2) Fz += f(k);
        // Exact: piecewise-linear P r integrated on [0, r_cut] (constant beyond 0.61).
        auto F = [&](double a, double b, double Pa, double slope) {  // int_a^b (Pa + slope (x - a)) x dx
            return Pa * (b * b - a * a) / 2 + slope * ((b * b * b - a * a * a) / 3 - a * (b * b - a * a) / 2);
        };
        double exact = 0;
        for (size_t k = 0; k + 1 < r.size(); ++k) {
            const double a = r[k], b = std::min(r[k + 1], r_cut);
            if (b > a) exact += F(a, b, P[k], (P[k + 1] - P[k]) / (r[k + 1] - r[k]));
        }
        if (r_cut > r.back()) exact += F(r.back(), r_cut, P.back(), 0);
        // The top side of the curved square runs from r = 0 to r(1,1) > 1, beyond every cut.
        EXPECT_NEAR(Fz, -exact, 1e-15 * 1e-5) << r_cut;
    }
}

TEST(PressureLoad, OrientationIndependentOfTheGivenEdgeDirection) {
    P2Mesh m = square_mesh(3, curved);
    EyeSolver a(m, 0.3);
    for (auto& e : m.surface_edges) std::swap(e[0], e[1]);
    EyeSolver b(m, 0.3);
    const Eigen::VectorXd fa = a.pressure_load({0.0}, {1.0}, 0.6), fb = b.pressure_load({0.0}, {1.0}, 0.6);
    EXPECT_LT(max_abs(fa - fb), 1e-15);
    // The uniform load pushes inward: negative u_z at the apex of the top side.
    EXPECT_LT(a.solve(a.pressure_load({0.0}, {1e-5}, INFINITY))(m.axis_nodes.back(), 1), 0);
}

TEST(PointEvaluation, ReproducesCoordinatesInsideOnBoundaryAndNaNOutside) {
    EyeSolver eye(mesh_of(annulus, 5), 0.3);
    const P2Mesh& m = eye.mesh();
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> U(0, 1);
    Eigen::MatrixX2d pts(300, 2);
    for (int k = 0; k < 200; ++k) pts.row(k) = annulus(U(gen), U(gen)).transpose();
    // Points on the curved mesh boundary: on the P2 arcs of the surface edges.
    for (int k = 200; k < 290; ++k) {
        const auto& e = m.surface_edges[k % m.surface_edges.size()];
        const double t = U(gen);
        pts.row(k) = (1 - t) * (1 - 2 * t) * m.points.row(e[0]) + t * (2 * t - 1) * m.points.row(e[1]) +
                     4 * t * (1 - t) * m.points.row(e[2]);
    }
    for (int k = 290; k < 300; ++k) pts.row(k) << 0.01 * (k - 290), 0.1 + 0.03 * (k - 290);  // in the hole rho < 0.5
    // The isoparametric space contains r and z exactly.
    const Eigen::MatrixXd val = evaluate_at_points(eye, m.points, pts);
    for (int k = 0; k < 290; ++k) EXPECT_LT((val.row(k) - pts.row(k)).norm(), 1e-13) << k;
    for (int k = 290; k < 300; ++k) EXPECT_TRUE(std::isnan(val(k, 0))) << k;
    Eigen::MatrixX2d far(2, 2);
    far << 5.0, 5.0, -1.0, 0.2;
    EXPECT_TRUE(evaluate_at_points(eye, m.points, far).array().isNaN().all());
}

// Quarter annulus e^-4 <= rho <= 1 graded like the eye meshes: elements are isotropic and their
// size is proportional to rho, 55x smaller on the inner arc than on the outer one.
Eigen::Vector2d graded_annulus(double s, double t) {
    const double rho = std::exp(-4 * (1 - t)), phi = (1 - s) * M_PI / 2;
    return {rho * std::cos(phi), rho * std::sin(phi)};
}

TEST(PointLocator, LocatedPointsInsideTheirElementOthersNotFoundFewCandidatesOnAGradedMesh) {
    const P2Mesh m = square_mesh(24, graded_annulus, Layout::Annulus);
    const PointLocator loc(m);
    std::mt19937 gen(11);
    std::uniform_real_distribution<double> U(0, 1);
    int most = 0;
    for (int k = 0; k < 2000; ++k) {
        // Half the points within 2 % of the inner arc, where the elements are smallest.
        const Eigen::Vector2d p = graded_annulus(U(gen), k % 2 ? U(gen) : 0.02 * U(gen));
        const auto hit = loc.locate(p(0), p(1));
        ASSERT_GE(hit.element, 0) << k;
        EXPECT_GE(hit.xi, 0);
        EXPECT_GE(hit.eta, 0);
        EXPECT_LE(hit.xi + hit.eta, 1);
        const p2::Shape s = p2::shape(hit.xi, hit.eta);
        // 1e-12: Newton stops at a step of 1e-14 in reference coordinates, times diameters <= 1.
        EXPECT_LT((element_nodes(m, hit.element).transpose() * s.N - p).norm(), 1e-12) << k;
        most = std::max(most, loc.candidates(p(0), p(1)));
    }
    // A leaf lists at most 8 elements unless splitting it shortens no list, i.e. where the
    // padded boxes of the elements around a vertex all meet; a uniform grid sized by the mean
    // element area lists tens of elements per cell along the inner arc of this mesh.
    EXPECT_LE(most, 16);
    // Outside: in the hole, beyond the outer arc, left of the axis, far away, not a number.
    const double hole = 0.5 * std::exp(-4.0);
    const double outside[][2] = {{hole * 0.6, hole * 0.8}, {0.8, 0.8}, {-0.1, 0.5}, {5, 5}, {NAN, 0.5}, {0.5, INFINITY}};
    for (const auto& q : outside) {
        EXPECT_EQ(loc.locate(q[0], q[1]).element, -1) << q[0] << ", " << q[1];
    }
    EXPECT_EQ(loc.candidates(5, 5), 0);
}

TEST(PointLocator, PointsInOrderAlongLinesGiveTheSameHitsAsInAnyOrder) {
    // locate() first tries the element of the previous point: the answer must not depend on it.
    const P2Mesh m = square_mesh(24, graded_annulus, Layout::Annulus);
    const PointLocator along(m), shuffled(m);
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i <= 40; ++i)      // radial lines, inner arc to outer arc, and through the hole
        for (int j = -5; j <= 200; ++j) pts.push_back(graded_annulus(i / 40.0, j / 200.0));
    std::vector<int> order(pts.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
    std::shuffle(order.begin(), order.end(), std::mt19937(5));
    std::vector<PointLocator::Hit> a(pts.size()), b(pts.size());
    for (size_t k = 0; k < pts.size(); ++k) a[k] = along.locate(pts[k](0), pts[k](1));
    for (int k : order) b[k] = shuffled.locate(pts[k](0), pts[k](1));
    int found = 0;
    for (size_t k = 0; k < pts.size(); ++k) {
        EXPECT_EQ(a[k].element, b[k].element) << k;
        EXPECT_EQ(a[k].xi, b[k].xi) << k;  // bitwise: the same element, the same Newton iterates
        EXPECT_EQ(a[k].eta, b[k].eta) << k;
        found += a[k].element >= 0;
    }
    EXPECT_EQ(found, 41 * 201);  // the 5 points per line in the hole are not found, all others are
}

TEST(Stress, FiniteOnTheAxisAndHoopLimitThere) {
    EyeSolver eye(square_mesh(4, curved), 0.49);
    eye.set_modulus(0.2);
    const Eigen::MatrixX2d u = eye.solve(eye.pressure_load({0.0, 0.5}, {3e-5, -1e-5}, 0.6));
    ASSERT_TRUE(u.allFinite());
    const Eigen::MatrixXd S = recover_stresses(eye, u);
    EXPECT_TRUE(S.allFinite());
    EXPECT_TRUE(von_mises(S).allFinite());
    Eigen::MatrixX2d axis(3, 2);
    axis << 0.0, 0.0, 0.0, 0.37, 0.0, 0.7;
    const Eigen::MatrixXd Sa = stress_at_points(eye, u, axis, Eigen::VectorXd());
    EXPECT_TRUE(Sa.allFinite());
    // On the axis u_r/r -> du_r/dr, so S_tt = S_rr there exactly (axial symmetry).
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(Sa(k, 2), Sa(k, 0), 1e-12 * Sa.cwiseAbs().maxCoeff());
}

TEST(Stress, VonMisesOfKnownTensors) {
    Eigen::MatrixXd S(3, 4);
    S << -1, -1, -1, 0,   // hydrostatic
        1, 0, 0, 0,       // uniaxial
        0, 0, 0, 1;       // pure shear
    const Eigen::VectorXd v = von_mises(S);
    EXPECT_NEAR(v(0), 0, 1e-15);
    EXPECT_NEAR(v(1), 1, 1e-15);
    EXPECT_NEAR(v(2), std::sqrt(3.0), 1e-15);
}

TEST(EyeSolver, RejectsBadInput) {
    const P2Mesh good = square_mesh(2, straight);
    EXPECT_THROW(EyeSolver(good, 0.5), std::invalid_argument);
    EXPECT_THROW(EyeSolver(good, -0.1), std::invalid_argument);
    EXPECT_THROW(EyeSolver(good, NAN), std::invalid_argument);
    EXPECT_THROW(EyeSolver(good, 0.3, 3), std::invalid_argument);
    {
        P2Mesh m = good;
        std::swap(m.triangles[0][1], m.triangles[0][2]);  // clockwise
        std::swap(m.triangles[0][3], m.triangles[0][5]);
        EXPECT_THROW(EyeSolver(m, 0.3), std::invalid_argument);
    }
    {
        P2Mesh m = good;
        m.bottom_nodes.clear();
        EXPECT_THROW(EyeSolver(m, 0.3), std::invalid_argument);
    }
    {
        P2Mesh m = good;
        m.triangles[1][0] = 1000;
        EXPECT_THROW(EyeSolver(m, 0.3), std::invalid_argument);
    }
    {
        P2Mesh m = good;
        m.points.conservativeResize(m.points.rows() + 1, 2);
        m.points.row(m.points.rows() - 1) << 0.5, 0.5;  // orphan node
        EXPECT_THROW(EyeSolver(m, 0.3), std::invalid_argument);
    }
    {
        P2Mesh m = good;
        m.surface_edges.push_back({m.triangles[0][0], m.triangles[0][2], m.triangles[0][5]});  // interior edge
        EXPECT_THROW(EyeSolver(m, 0.3), std::invalid_argument);
    }
    EyeSolver eye(good, 0.3);
    EXPECT_THROW(eye.set_modulus(0), std::invalid_argument);
    EXPECT_THROW(eye.set_modulus(INFINITY), std::invalid_argument);
    EXPECT_THROW(eye.set_modulus_field(Eigen::VectorXd::Ones(3)), std::invalid_argument);
    Eigen::VectorXd bad = Eigen::VectorXd::Ones(eye.quadrature_points().rows());
    bad(5) = -1;
    EXPECT_THROW(eye.set_modulus_field(bad), std::invalid_argument);
    EXPECT_THROW(eye.solve(Eigen::VectorXd::Zero(3)), std::invalid_argument);
    EXPECT_THROW(eye.pressure_load({0.0, 0.0}, {1.0, 2.0}, 1.0), std::invalid_argument);
    EXPECT_THROW(eye.pressure_load({0.0}, {NAN}, 1.0), std::invalid_argument);
    EXPECT_THROW(eye.pressure_load({0.0, 1.0}, {1.0}, 1.0), std::invalid_argument);
}
