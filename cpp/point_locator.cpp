#include "point_locator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "p2_element.hpp"

namespace eyelens {
namespace {

// Each curved edge bulges from its chord by at most |mid - chord midpoint|, and the map
// deviates from the affine one by at most the sum of these (L_a L_b <= 1/4).
double bulge(const p2::Nodes& X) {
    double b = 0;
    for (const auto& ed : p2::kEdges) b += (X.row(ed[2]) - 0.5 * (X.row(ed[0]) + X.row(ed[1]))).norm();
    return b;
}

// Nearest point of the reference triangle to (xi, eta) in the reference metric.
Eigen::Vector2d project_to_reference(Eigen::Vector2d p) {
    if (p(0) >= 0 && p(1) >= 0 && p(0) + p(1) <= 1) return p;
    const Eigen::Vector2d v[3] = {{0, 0}, {1, 0}, {0, 1}};
    Eigen::Vector2d best = v[0];
    double best_d = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d a = v[k], d = v[(k + 1) % 3] - a;
        const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
        const Eigen::Vector2d q = a + t * d;
        if ((p - q).squaredNorm() < best_d) { best_d = (p - q).squaredNorm(); best = q; }
    }
    return best;
}

}  // namespace

PointLocator::PointLocator(const P2Mesh& mesh) : mesh_(mesh) {
    const int M = static_cast<int>(mesh.triangles.size());
    std::vector<Eigen::Vector4d> box(M);  // rmin, rmax, zmin, zmax
    diam_.resize(M);
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = element_nodes(mesh, e);
        const Eigen::Vector2d lo = X.colwise().minCoeff(), hi = X.colwise().maxCoeff();
        diam_[e] = (hi - lo).norm();
        const double pad = bulge(X) + kMaxTol * diam_[e];
        box[e] << lo(0) - pad, hi(0) + pad, lo(1) - pad, hi(1) + pad;
    }
    double rmin = std::numeric_limits<double>::infinity(), rmax = -rmin, zmin = rmin, zmax = -rmin;
    for (const auto& b : box) {
        rmin = std::min(rmin, b(0)); rmax = std::max(rmax, b(1));
        zmin = std::min(zmin, b(2)); zmax = std::max(zmax, b(3));
    }
    // About one element per cell on average.
    const double area = (rmax - rmin) * (zmax - zmin);
    cell_ = std::sqrt(area / std::max(M, 1));
    r0_ = rmin; z0_ = zmin;
    nr_ = std::max(1, static_cast<int>(std::ceil((rmax - rmin) / cell_)));
    nz_ = std::max(1, static_cast<int>(std::ceil((zmax - zmin) / cell_)));
    auto cells = [&](const Eigen::Vector4d& b, auto&& f) {
        const int i0 = std::clamp(static_cast<int>((b(0) - r0_) / cell_), 0, nr_ - 1);
        const int i1 = std::clamp(static_cast<int>((b(1) - r0_) / cell_), 0, nr_ - 1);
        const int j0 = std::clamp(static_cast<int>((b(2) - z0_) / cell_), 0, nz_ - 1);
        const int j1 = std::clamp(static_cast<int>((b(3) - z0_) / cell_), 0, nz_ - 1);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) f(j * nr_ + i);
    };
    start_.assign(static_cast<size_t>(nr_) * nz_ + 1, 0);
    for (int e = 0; e < M; ++e) cells(box[e], [&](int c) { ++start_[c + 1]; });
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(start_.back());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (int e = 0; e < M; ++e) cells(box[e], [&](int c) { items_[fill[c]++] = e; });
}

// False when (r, z) lies farther than pad outside the straight triangle of the corners: then it
// is farther than pad - bulge from the curved element too (see the constructor), and the Newton
// inversion can be skipped. Bucket cells near the finely meshed surface list tens of elements;
// without this test each point paid a Newton solve per candidate (36k strip points took ~1 s).
static bool near_straight_triangle(const p2::Nodes& X, const Eigen::Vector2d& target, double pad) {
    for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d a = X.row(k), b = X.row((k + 1) % 3), c = X.row((k + 2) % 3);
        const Eigen::Vector2d d = b - a;
        const double len = d.norm();
        // Signed distance of the target outside edge ab (positive on the side away from c).
        const double cross_t = d(0) * (target(1) - a(1)) - d(1) * (target(0) - a(0));
        const double cross_c = d(0) * (c(1) - a(1)) - d(1) * (c(0) - a(0));
        if (!(len > 0) || cross_c == 0) return true;  // degenerate: let Newton decide
        const double outside = -std::copysign(1.0, cross_c) * cross_t / len;
        if (outside > pad) return false;
    }
    return true;
}

bool PointLocator::try_element(int e, double r, double z, double tol, Hit& hit, double& dist) const {
    const p2::Nodes X = element_nodes(mesh_, e);
    const Eigen::Vector2d target(r, z);
    // 1e-9 * diam: round-off margin, so that points on an edge are never rejected.
    if (!near_straight_triangle(X, target, bulge(X) + (tol + 1e-9) * diam_[e])) return false;
    Eigen::Vector2d xi(1.0 / 3, 1.0 / 3);
    for (int it = 0; it < 40; ++it) {
        const p2::Shape s = p2::shape(xi(0), xi(1));
        const Eigen::Matrix2d J = p2::jacobian(X, s);
        if (!(std::fabs(J.determinant()) > 0)) return false;
        const Eigen::Vector2d d = J.inverse() * (target - X.transpose() * s.N);
        xi += d;
        // Far outside the reference triangle the map folds over: not this element.
        if (!xi.allFinite() || xi.cwiseAbs().maxCoeff() > 4) return false;
        if (d.norm() < 1e-14) break;
    }
    // Newton must have found the preimage (to round-off) before we measure the distance.
    const p2::Shape s = p2::shape(xi(0), xi(1));
    if ((X.transpose() * s.N - target).norm() > 1e-10 * diam_[e]) return false;
    const Eigen::Vector2d xc = project_to_reference(xi);
    if (xc == xi) {
        dist = 0;  // inside
    } else {
        const p2::Shape sc = p2::shape(xc(0), xc(1));
        dist = (X.transpose() * sc.N - target).norm();
        if (dist > tol * diam_[e]) return false;
    }
    hit.element = e;
    hit.xi = xc(0);
    hit.eta = xc(1);
    return true;
}

PointLocator::Hit PointLocator::locate(double r, double z, double tol) const {
    Hit best;
    tol = std::min(tol, kMaxTol);
    if (!std::isfinite(r) || !std::isfinite(z)) return best;
    const double fi = (r - r0_) / cell_, fj = (z - z0_) / cell_;
    if (fi < 0 || fj < 0 || fi >= nr_ || fj >= nz_) return best;
    const int c = static_cast<int>(fj) * nr_ + static_cast<int>(fi);
    double best_d = std::numeric_limits<double>::infinity();
    for (int k = start_[c]; k < start_[c + 1]; ++k) {
        Hit h;
        double d;
        if (try_element(items_[k], r, z, tol, h, d) && d < best_d) {
            best = h;
            best_d = d;
            if (d == 0) break;  // strictly inside: no better candidate exists
        }
    }
    return best;
}

}  // namespace eyelens
