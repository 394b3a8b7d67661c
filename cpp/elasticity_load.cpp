// The load vector of a normal pressure P(r) on boundary edges: -int P (w.n) r ds, each curved
// edge split where r crosses r_cut and the samples, so every piece is integrated exactly.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "elasticity_impl.hpp"
#include "format.hpp"

namespace eyelens {
namespace {

// Piecewise-linear P(r): constant beyond the samples.
struct PressureProfile {
    const std::vector<double>& r;
    const std::vector<double>& P;
    // Index k of the linear piece [r_k, r_{k+1}] that contains x (-1 below, n-1 above).
    int piece(double x) const {
        return static_cast<int>(std::upper_bound(r.begin(), r.end(), x) - r.begin()) - 1;
    }
    double eval_on(int k, double x) const {
        const int n = static_cast<int>(r.size());
        if (k < 0) return P.front();
        if (k >= n - 1) return P.back();
        return P[k] + (P[k + 1] - P[k]) * (x - r[k]) / (r[k + 1] - r[k]);
    }
};

// Roots in (0, 1) of a t^2 + b t + c = 0.
void roots_in_unit(double a, double b, double c, std::vector<double>& out) {
    const double eps = 1e-13;
    auto keep = [&](double t) { if (t > eps && t < 1 - eps) out.push_back(t); };
    const double scale = std::fabs(a) + std::fabs(b) + std::fabs(c);
    if (scale == 0) return;
    if (std::fabs(a) <= 1e-14 * scale) {
        if (b != 0) keep(-c / b);
        return;
    }
    const double disc = b * b - 4 * a * c;
    if (disc < 0) return;
    const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    keep(q / a);
    if (q != 0) keep(c / q);
}

}  // namespace

Eigen::VectorXd EyeSolver::pressure_load(const std::vector<double>& r, const std::vector<double>& P,
                                         double r_cut) const {
    return boundary_pressure_load(impl_->mesh.surface_edges, r, P, r_cut);
}

Eigen::VectorXd EyeSolver::boundary_pressure_load(const std::vector<std::array<int, 3>>& edges,
                                                  const std::vector<double>& r, const std::vector<double>& P,
                                                  double r_cut) const {
    if (r.empty() || r.size() != P.size())
        throw std::invalid_argument("pressure samples: r and P must be non-empty and of equal length (got " +
                                    std::to_string(r.size()) + " and " + std::to_string(P.size()) + ")");
    for (size_t k = 0; k < r.size(); ++k) {
        if (!std::isfinite(r[k]) || !std::isfinite(P[k]))
            throw std::invalid_argument("pressure samples: r[" + std::to_string(k) + "], P[" + std::to_string(k) +
                                        "] must be finite");
        if (k > 0 && !(r[k] > r[k - 1]))
            throw std::invalid_argument("pressure samples: r must be strictly increasing (r[" + std::to_string(k) +
                                        "] = " + format_number(r[k]) + ")");
    }
    if (std::isnan(r_cut)) throw std::invalid_argument("r_cut: must not be NaN");
    const PressureProfile prof{r, P};
    static const LineRule gauss = gauss_legendre(4);  // P r N (n ds) has degree 7 in t on a piece
    const Eigen::MatrixX2d& x = impl_->mesh.points;
    Eigen::VectorXd f = Eigen::VectorXd::Zero(2 * x.rows());
    std::vector<double> cuts;
    for (const auto& given : edges) {
        const auto ed = impl_->oriented_boundary_edge(given, "load edges");
        const Eigen::Vector2d xa = x.row(ed[0]), xb = x.row(ed[1]), xm = x.row(ed[2]);
        // x(t) = xa N_a + xb N_b + xm N_m = A t^2 + B t + xa.
        const Eigen::Vector2d A = 2 * xa + 2 * xb - 4 * xm, B = -3 * xa - xb + 4 * xm;
        double rlo = std::min(xa(0), xb(0)), rhi = std::max(xa(0), xb(0));
        if (A(0) != 0) {
            const double tv = -B(0) / (2 * A(0));
            if (tv > 0 && tv < 1) {
                const double rv = (A(0) * tv + B(0)) * tv + xa(0);
                rlo = std::min(rlo, rv);
                rhi = std::max(rhi, rv);
            }
        }
        if (rlo > r_cut) continue;  // entirely unloaded
        cuts.assign({0.0, 1.0});
        if (std::isfinite(r_cut)) roots_in_unit(A(0), B(0), xa(0) - r_cut, cuts);
        for (auto k = std::upper_bound(r.begin(), r.end(), rlo); k != r.end() && *k < rhi; ++k)
            roots_in_unit(A(0), B(0), xa(0) - *k, cuts);
        std::sort(cuts.begin(), cuts.end());
        for (size_t p = 0; p + 1 < cuts.size(); ++p) {
            const double ta = cuts[p], tb = cuts[p + 1];
            if (tb - ta <= 0) continue;
            const double tm = 0.5 * (ta + tb), rm = (A(0) * tm + B(0)) * tm + xa(0);
            if (rm > r_cut) continue;
            const int piece = prof.piece(rm);  // no sample inside (ta, tb): one linear piece
            for (size_t g = 0; g < gauss.t.size(); ++g) {
                const double t = ta + (tb - ta) * gauss.t[g], wt = (tb - ta) * gauss.w[g];
                const Eigen::Vector2d xt = (A * t + B) * t + xa, dx = 2 * A * t + B;
                const double Pt = prof.eval_on(piece, xt(0));
                // Outward n ds = (dz, -dr) dt for the triangle's counter-clockwise direction.
                const Eigen::Vector2d nds(dx(1), -dx(0));
                const double Nt[3] = {(1 - t) * (1 - 2 * t), t * (2 * t - 1), 4 * t * (1 - t)};
                const double c = -Pt * xt(0) * wt;
                for (int i = 0; i < 3; ++i) {
                    f(2 * ed[i]) += c * Nt[i] * nds(0);
                    f(2 * ed[i] + 1) += c * Nt[i] * nds(1);
                }
            }
        }
    }
    return f;
}

}  // namespace eyelens
