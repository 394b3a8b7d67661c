// Assembly of the r-weighted axisymmetric elasticity problem (docs/derivations.md D8):
//   int [lambda div u div w + 2 mu (eps_rr eps_rr + eps_zz eps_zz + eps_tt eps_tt
//        + 2 eps_rz eps_rz)] r dr dz = -int_Gamma_out P (w.n) r ds,
// and the fields at the quadrature points (strains, interpolated nodal values).
#include <algorithm>
#include <stdexcept>
#include <string>

#include "elasticity_impl.hpp"
#include "timing.hpp"

namespace eyelens {
namespace {

using Mat4 = Eigen::Matrix4d;
using B4x12 = Eigen::Matrix<double, 4, 12>;
using Mat12 = Eigen::Matrix<double, 12, 12>;

// D for the strain vector (eps_rr, eps_zz, eps_tt, gamma_rz).
Mat4 elasticity_D(double E, double nu) {
    const Lame L = lame(E, nu);
    Mat4 D = Mat4::Zero();
    D.topLeftCorner<3, 3>().setConstant(L.lambda);
    for (int i = 0; i < 3; ++i) D(i, i) += 2 * L.mu;
    D(3, 3) = L.mu;
    return D;
}

// Strain-displacement matrix at a point with radius r > 0; columns are node-interleaved dofs.
B4x12 strain_matrix(const p2::Shape& s, const p2::Mapped& m) {
    B4x12 B = B4x12::Zero();
    const double r = m.x(0);
    for (int i = 0; i < 6; ++i) {
        B(0, 2 * i) = m.dNdx(i, 0);
        B(1, 2 * i + 1) = m.dNdx(i, 1);
        B(2, 2 * i) = s.N(i) / r;
        B(3, 2 * i) = m.dNdx(i, 1);
        B(3, 2 * i + 1) = m.dNdx(i, 0);
    }
    return B;
}

}  // namespace

// Element matrices summed into K; E at the quadrature points from field, or 1.
void EyeSolver::System::assemble(const Impl& geo, const Eigen::VectorXd* field) {
    const auto t0 = Clock::now();
    const int M = static_cast<int>(geo.mesh.triangles.size());
    const int nq = static_cast<int>(geo.ref.size());
    const Mat4 D1 = elasticity_D(1.0, geo.nu);
    const bool first = K.nonZeros() == 0;
    std::vector<Eigen::Triplet<double>> trip;
    if (first) trip.reserve(static_cast<size_t>(M) * 144);
    else std::fill(K.valuePtr(), K.valuePtr() + K.nonZeros(), 0.0);
    Mat12 Ke;
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = element_nodes(geo.mesh, e);
        Ke.setZero();
        for (int q = 0; q < nq; ++q) {
            const p2::Mapped m = p2::map(X, geo.ref[q]);
            const B4x12 B = strain_matrix(geo.ref[q], m);
            const double Eq = field ? (*field)(static_cast<Eigen::Index>(e) * nq + q) : 1.0;
            Ke.noalias() += (geo.rule->w[q] * m.detJ * m.x(0) * Eq) * (B.transpose() * (D1 * B));
        }
        for (int a = 0; a < 12; ++a) {
            const int ga = geo.free_index[geo.dof(e, a)];
            if (ga < 0) continue;
            for (int b = 0; b < 12; ++b) {
                const int gb = geo.free_index[geo.dof(e, b)];
                if (gb < 0) continue;
                if (first) trip.emplace_back(ga, gb, Ke(a, b));
                else K.coeffRef(ga, gb) += Ke(a, b);
            }
        }
    }
    if (first) {
        const int n = static_cast<int>(geo.free_dofs.size());
        K.resize(n, n);
        K.setFromTriplets(trip.begin(), trip.end());
        K.makeCompressed();
    }
    factorized = false;
    t_assembly = seconds_since(t0);
}

Eigen::MatrixXd EyeSolver::strains_at_quadrature(const Eigen::MatrixX2d& u) const {
    check_nodal_rows(impl_->mesh, u.rows(), "u");
    const int M = static_cast<int>(impl_->mesh.triangles.size()), nq = points_per_element();
    Eigen::MatrixXd eps(static_cast<Eigen::Index>(M) * nq, 4);
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = element_nodes(impl_->mesh, e);
        const p2::Nodes ue = element_values(u, impl_->mesh.triangles[e]);
        for (int q = 0; q < nq; ++q) {
            const p2::Mapped m = p2::map(X, impl_->ref[q]);
            const Eigen::Matrix2d G = ue.transpose() * m.dNdx;  // G(i, j) = d u_i / d x_j
            const double ur = impl_->ref[q].N.dot(ue.col(0));
            eps.row(static_cast<Eigen::Index>(e) * nq + q) << G(0, 0), G(1, 1), ur / m.x(0), G(0, 1) + G(1, 0);
        }
    }
    return eps;
}

Eigen::MatrixXd EyeSolver::interpolate_at_quadrature(const Eigen::MatrixXd& nodal) const {
    check_nodal_rows(impl_->mesh, nodal.rows(), "nodal");
    const int M = static_cast<int>(impl_->mesh.triangles.size()), nq = points_per_element();
    Eigen::MatrixXd out(static_cast<Eigen::Index>(M) * nq, nodal.cols());
    Eigen::MatrixXd fe(6, nodal.cols());
    for (int e = 0; e < M; ++e) {
        for (int i = 0; i < 6; ++i) fe.row(i) = nodal.row(impl_->mesh.triangles[e][i]);
        for (int q = 0; q < nq; ++q)
            out.row(static_cast<Eigen::Index>(e) * nq + q) = impl_->ref[q].N.transpose() * fe;
    }
    return out;
}

}  // namespace eyelens
