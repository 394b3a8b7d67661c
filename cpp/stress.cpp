#include "stress.hpp"

#include <Eigen/SparseCholesky>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "errors.hpp"
#include "format.hpp"
#include "p2_element.hpp"
#include "point_locator.hpp"
#include "quadrature.hpp"

namespace eyelens {
namespace {

// (S_rr, S_zz, S_tt, S_rz) from (eps_rr, eps_zz, eps_tt, gamma_rz).
Eigen::Vector4d hooke(const Eigen::Vector4d& eps, double E, double nu) {
    const Lame L = lame(E, nu);
    const double div = eps(0) + eps(1) + eps(2);
    return {L.lambda * div + 2 * L.mu * eps(0), L.lambda * div + 2 * L.mu * eps(1),
            L.lambda * div + 2 * L.mu * eps(2), L.mu * eps(3)};
}

void check_tol(double tol) {
    if (!(tol >= 0 && tol <= PointLocator::kMaxTol))
        throw std::invalid_argument("tol = " + format_number(tol) + ": allowed range is [0, " +
                                    format_number(PointLocator::kMaxTol) + "]");
}

}  // namespace

Eigen::MatrixXd stress_at_quadrature(const EyeSolver& eye, const Eigen::MatrixX2d& u) {
    const Eigen::MatrixXd eps = eye.strains_at_quadrature(u);
    const Eigen::VectorXd E = eye.modulus_at_quadrature();
    Eigen::MatrixXd S(eps.rows(), 4);
    for (Eigen::Index k = 0; k < eps.rows(); ++k)
        S.row(k) = hooke(eps.row(k).transpose(), E(k), eye.nu()).transpose();
    return S;
}

Eigen::MatrixXd recover_stresses(const EyeSolver& eye, const Eigen::MatrixX2d& u) {
    const P2Mesh& mesh = eye.mesh();
    const Eigen::Index N = mesh.points.rows();
    const int M = static_cast<int>(mesh.triangles.size()), nq = eye.points_per_element();
    const Eigen::MatrixXd Sq = stress_at_quadrature(eye, u);
    const Eigen::VectorXd& w = eye.quadrature_weights();
    const TriangleRule& rule = triangle_rule(eye.quadrature_degree());

    std::vector<int> vertex(N, -1);
    int nv = 0;
    for (const auto& t : mesh.triangles)
        for (int i = 0; i < 3; ++i)
            if (vertex[t[i]] < 0) vertex[t[i]] = nv++;
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(M) * 9);
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(nv, 4);
    for (int e = 0; e < M; ++e) {
        Eigen::Matrix3d Me = Eigen::Matrix3d::Zero();
        Eigen::Matrix<double, 3, 4> be = Eigen::Matrix<double, 3, 4>::Zero();
        for (int q = 0; q < nq; ++q) {
            const auto L = p2::barycentric(rule.xi[q][0], rule.xi[q][1]);
            const Eigen::Vector3d l(L[0], L[1], L[2]);
            const Eigen::Index k = static_cast<Eigen::Index>(e) * nq + q;
            Me.noalias() += w(k) * l * l.transpose();
            be.noalias() += w(k) * l * Sq.row(k);
        }
        const auto& t = mesh.triangles[e];
        for (int i = 0; i < 3; ++i) {
            b.row(vertex[t[i]]) += be.row(i);
            for (int j = 0; j < 3; ++j) trip.emplace_back(vertex[t[i]], vertex[t[j]], Me(i, j));
        }
    }
    Eigen::SparseMatrix<double> Mass(nv, nv);
    Mass.setFromTriplets(trip.begin(), trip.end());
    Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt(Mass);
    if (llt.info() != Eigen::Success)
        fail("stress_projection", "the r-weighted P1 mass matrix is singular");
    const Eigen::MatrixXd Sv = llt.solve(b);

    Eigen::MatrixXd S(N, 4);
    for (const auto& t : mesh.triangles) {
        for (int i = 0; i < 3; ++i) S.row(t[i]) = Sv.row(vertex[t[i]]);
        S.row(t[3]) = 0.5 * (Sv.row(vertex[t[0]]) + Sv.row(vertex[t[1]]));
        S.row(t[4]) = 0.5 * (Sv.row(vertex[t[1]]) + Sv.row(vertex[t[2]]));
        S.row(t[5]) = 0.5 * (Sv.row(vertex[t[2]]) + Sv.row(vertex[t[0]]));
    }
    return S;
}

Eigen::MatrixXd evaluate_at_points(const EyeSolver& eye, const Eigen::MatrixXd& nodal,
                                   const Eigen::MatrixX2d& points, double tol) {
    const P2Mesh& mesh = eye.mesh();
    check_nodal_rows(mesh, nodal.rows(), "nodal");
    check_tol(tol);
    const PointLocator& loc = eye.locator();
    Eigen::MatrixXd out(points.rows(), nodal.cols());
    for (Eigen::Index p = 0; p < points.rows(); ++p) {
        const auto hit = loc.locate(points(p, 0), points(p, 1), tol);
        if (hit.element < 0) {
            out.row(p).setConstant(std::numeric_limits<double>::quiet_NaN());
            continue;
        }
        const p2::Shape s = p2::shape(hit.xi, hit.eta);
        out.row(p).setZero();
        for (int i = 0; i < 6; ++i) out.row(p) += s.N(i) * nodal.row(mesh.triangles[hit.element][i]);
    }
    return out;
}

Eigen::MatrixXd stress_at_points(const EyeSolver& eye, const Eigen::MatrixX2d& u, const Eigen::MatrixX2d& points,
                                 const Eigen::VectorXd& E_points, double tol) {
    const P2Mesh& mesh = eye.mesh();
    check_nodal_rows(mesh, u.rows(), "u");
    check_tol(tol);
    const bool field = E_points.size() > 0;
    if (field && E_points.size() != points.rows())
        throw std::invalid_argument("E_points: expected one value per point (" + std::to_string(points.rows()) + ")");
    if (!field && !eye.homogeneous())
        throw std::invalid_argument("E_points: required, the solver has a modulus field");
    const PointLocator& loc = eye.locator();
    Eigen::MatrixXd out(points.rows(), 4);
    for (Eigen::Index p = 0; p < points.rows(); ++p) {
        const auto hit = loc.locate(points(p, 0), points(p, 1), tol);
        const double E = field ? E_points(p) : eye.modulus();
        if (hit.element < 0 || !(std::isfinite(E) && E > 0)) {
            out.row(p).setConstant(std::numeric_limits<double>::quiet_NaN());
            continue;
        }
        const p2::Nodes X = element_nodes(mesh, hit.element);
        const p2::Shape s = p2::shape(hit.xi, hit.eta);
        const p2::Mapped m = p2::map(X, s);
        const p2::Nodes ue = element_values(u, mesh.triangles[hit.element]);
        const Eigen::Matrix2d G = ue.transpose() * m.dNdx;
        const double diam = (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
        // Rounding in the interpolated u_r is ~1e-16 |u|, so below 1e-8 h the quotient would
        // lose half its digits, while the limit is exact to O(r/h) there.
        const double r = m.x(0);
        const double hoop = r > 1e-8 * diam ? s.N.dot(ue.col(0)) / r : G(0, 0);
        const Eigen::Vector4d eps(G(0, 0), G(1, 1), hoop, G(0, 1) + G(1, 0));
        out.row(p) = hooke(eps, E, eye.nu()).transpose();
    }
    return out;
}

Eigen::VectorXd von_mises(const Eigen::MatrixXd& S) {
    if (S.cols() != 4) throw std::invalid_argument("S: expected 4 columns (S_rr, S_zz, S_tt, S_rz)");
    Eigen::VectorXd v(S.rows());
    for (Eigen::Index k = 0; k < S.rows(); ++k) {
        const double a = S(k, 0) - S(k, 1), b = S(k, 1) - S(k, 2), c = S(k, 2) - S(k, 0);
        v(k) = std::sqrt(0.5 * (a * a + b * b + c * c) + 3 * S(k, 3) * S(k, 3));
    }
    return v;
}

}  // namespace eyelens
