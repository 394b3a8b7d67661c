#include "point_locator.hpp"

#include <algorithm>
#include <atomic>
#include <cstdint>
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

constexpr int kLeafSize = 8;   // split a node listing more elements than this
constexpr int kMaxDepth = 30;  // a guard only: the finest mesh is far coarser than 2^-30 of its box

}  // namespace

// Ids from 1: a thread's remembered element belongs to one locator, never to a later one that
// happens to live at the same address.
static std::atomic<std::uint64_t> next_id{1};

PointLocator::PointLocator(const P2Mesh& mesh) : mesh_(mesh), id_(next_id++) {
    const int M = static_cast<int>(mesh.triangles.size());
    std::vector<Eigen::Vector4d> box(M);  // rmin, rmax, zmin, zmax
    diam_.resize(M);
    bulge_.resize(M);
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = element_nodes(mesh, e);
        const Eigen::Vector2d lo = X.colwise().minCoeff(), hi = X.colwise().maxCoeff();
        diam_[e] = (hi - lo).norm();
        bulge_[e] = bulge(X);
        const double pad = bulge_[e] + kMaxTol * diam_[e];
        box[e] << lo(0) - pad, hi(0) + pad, lo(1) - pad, hi(1) + pad;
    }
    r0_ = z0_ = std::numeric_limits<double>::infinity();
    r1_ = z1_ = -r0_;
    for (const auto& b : box) {
        r0_ = std::min(r0_, b(0)); r1_ = std::max(r1_, b(1));
        z0_ = std::min(z0_, b(2)); z1_ = std::max(z1_, b(3));
    }
    // The mesh is strongly graded (elements at the surface are ~100x smaller than at the
    // bottom), so a uniform grid sized by the mean element listed ~44 elements per cell near
    // the surface; the tree refines until a leaf lists few elements, wherever they are small.
    std::vector<int> all(M);
    for (int e = 0; e < M; ++e) all[e] = e;
    nodes_.emplace_back();
    auto build = [&](auto&& self, int node, double r0, double r1, double z0, double z1, const std::vector<int>& list,
                     int depth) -> void {
        const double rm = 0.5 * (r0 + r1), zm = 0.5 * (z0 + z1);
        std::vector<int> sub[4];
        bool progress = false;
        if (static_cast<int>(list.size()) > kLeafSize && depth < kMaxDepth) {
            for (int k = 0; k < 4; ++k) {
                const double a0 = k & 1 ? rm : r0, a1 = k & 1 ? r1 : rm;
                const double c0 = k & 2 ? zm : z0, c1 = k & 2 ? z1 : zm;
                for (int e : list)  // closed boxes: a point on a split line meets both sides' elements
                    if (box[e](0) <= a1 && box[e](1) >= a0 && box[e](2) <= c1 && box[e](3) >= c0) sub[k].push_back(e);
                progress = progress || sub[k].size() < list.size();
            }
        }
        if (!progress) {  // a leaf: splitting would not shorten any list
            nodes_[node].begin = static_cast<int>(items_.size());
            items_.insert(items_.end(), list.begin(), list.end());
            nodes_[node].end = static_cast<int>(items_.size());
            return;
        }
        const int child = static_cast<int>(nodes_.size());
        nodes_[node].child = child;
        nodes_.resize(nodes_.size() + 4);
        for (int k = 0; k < 4; ++k)
            self(self, child + k, k & 1 ? rm : r0, k & 1 ? r1 : rm, k & 2 ? zm : z0, k & 2 ? z1 : zm, sub[k], depth + 1);
    };
    build(build, 0, r0_, r1_, z0_, z1_, all, 0);
}

const PointLocator::Node* PointLocator::leaf(double r, double z) const {
    if (!(r >= r0_ && r <= r1_ && z >= z0_ && z <= z1_)) return nullptr;  // NaN too
    double r0 = r0_, r1 = r1_, z0 = z0_, z1 = z1_;
    const Node* n = &nodes_[0];
    while (n->child >= 0) {
        // The same midpoints and the same side for a point on them as in the constructor.
        const double rm = 0.5 * (r0 + r1), zm = 0.5 * (z0 + z1);
        const bool hi_r = r >= rm, hi_z = z >= zm;
        (hi_r ? r0 : r1) = rm;
        (hi_z ? z0 : z1) = zm;
        n = &nodes_[n->child + (hi_r ? 1 : 0) + (hi_z ? 2 : 0)];
    }
    return n;
}

int PointLocator::candidates(double r, double z) const {
    const Node* n = leaf(r, z);
    return n ? n->end - n->begin : 0;
}

// The least signed distance of (r, z) inside the edges of the straight triangle of the corners
// (negative outside); NaN for a degenerate triangle. A point more than pad outside is farther
// than pad - bulge from the curved element too (see the constructor), so its Newton inversion can
// be skipped; one more than bulge inside lies in the curved element.
static double straight_margin(const p2::Nodes& X, const Eigen::Vector2d& target) {
    double margin = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d a = X.row(k), b = X.row((k + 1) % 3), c = X.row((k + 2) % 3);
        const Eigen::Vector2d d = b - a;
        const double len = d.norm();
        const double cross_t = d(0) * (target(1) - a(1)) - d(1) * (target(0) - a(0));
        const double cross_c = d(0) * (c(1) - a(1)) - d(1) * (c(0) - a(0));
        if (!(len > 0) || cross_c == 0) return std::numeric_limits<double>::quiet_NaN();
        margin = std::min(margin, std::copysign(1.0, cross_c) * cross_t / len);
    }
    return margin;
}

static bool near_straight_triangle(const p2::Nodes& X, const Eigen::Vector2d& target, double pad) {
    const double m = straight_margin(X, target);
    return !(m < -pad);  // degenerate (NaN): let Newton decide
}

bool PointLocator::try_element(int e, double r, double z, double tol, Hit& hit, double& dist) const {
    const p2::Nodes X = element_nodes(mesh_, e);
    const Eigen::Vector2d target(r, z);
    // 1e-9 * diam: round-off margin, so that points on an edge are never rejected.
    if (!near_straight_triangle(X, target, bulge_[e] + (tol + 1e-9) * diam_[e])) return false;
    Eigen::Vector2d xi(1.0 / 3, 1.0 / 3);
    double prev = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 40; ++it) {
        const p2::Shape s = p2::shape(xi(0), xi(1));
        const Eigen::Matrix2d J = p2::jacobian(X, s);
        if (!(std::fabs(J.determinant()) > 0)) return false;
        const Eigen::Vector2d d = J.inverse() * (target - X.transpose() * s.N);
        xi += d;
        // Far outside the reference triangle the map folds over: not this element.
        if (!xi.allFinite() || xi.cwiseAbs().maxCoeff() > 4) return false;
        // Converged, or at the round-off floor: the step in reference coordinates cannot fall below
        // ~1e-16 |x| / (element size), which is above 1e-14 for the small elements at the surface
        // (every strip point there used to take all 40 iterations). Below 1e-11 a Newton step that
        // is not at least halved is round-off, not convergence.
        const double step = d.norm();
        if (step < 1e-14 || (step < 1e-11 && step > 0.5 * prev)) break;
        prev = step;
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
    // Most points lie deeper inside one element than its bulge: inside that curved element and,
    // elements not overlapping, in no other, so the scan below would return it. Go to it
    // directly, without a Newton solve on each neighbour near the point; try first the element
    // of this thread's previous point (callers pass points in order along lines, such as the
    // strip's depths below one foot point), which skips the tree as well.
    thread_local std::uint64_t last_owner = 0;  // the id_ of the locator that found last_element
    thread_local int last_element = -1;
    const Eigen::Vector2d target(r, z);
    auto clearly_in = [&](int e, Hit& out) {
        const p2::Nodes X = element_nodes(mesh_, e);
        if (!(straight_margin(X, target) > bulge_[e] + 1e-9 * diam_[e])) return false;  // 1e-9 diam: round-off
        double d;
        return try_element(e, r, z, tol, out, d) && d == 0;
    };
    Hit hit;
    if (last_owner == id_ && clearly_in(last_element, hit))
        return hit;
    const Node* n = leaf(r, z);
    if (!n) return best;
    for (int k = n->begin; k < n->end; ++k)
        if (clearly_in(items_[k], hit)) {
            last_owner = id_;
            last_element = hit.element;
            return hit;
        }
    double best_d = std::numeric_limits<double>::infinity();
    for (int k = n->begin; k < n->end; ++k) {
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
