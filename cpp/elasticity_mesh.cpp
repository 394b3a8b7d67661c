// What the mesh, nu and the rule fix (EyeSolver::Impl): the checks of the mesh, the
// quadrature points and weights, the boundary edges and the free dofs.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "elasticity_impl.hpp"
#include "format.hpp"

namespace eyelens {
namespace {

std::uint64_t edge_key(int a, int b) {
    if (a > b) std::swap(a, b);
    return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
}

}  // namespace

void EyeSolver::Impl::validate() {
    const Eigen::Index N = mesh.points.rows();
    if (N < 3) throw std::invalid_argument("mesh.points: need at least 3 nodes, got " + std::to_string(N));
    if (!mesh.points.allFinite()) throw std::invalid_argument("mesh.points: must be finite");
    const double scale = (mesh.points.colwise().maxCoeff() - mesh.points.colwise().minCoeff()).norm();
    if (mesh.points.col(0).minCoeff() < -1e-12 * scale)
        throw std::invalid_argument("mesh.points: r must be >= 0 (the meridian half-plane), min r = " +
                                    format_number(mesh.points.col(0).minCoeff()));
    if (mesh.triangles.empty()) throw std::invalid_argument("mesh.triangles: empty");
    check_triangles(mesh.triangles, N);
    std::vector<char> used(N, 0);
    for (const auto& t : mesh.triangles)
        for (int k : t) used[k] = 1;
    for (Eigen::Index k = 0; k < N; ++k)
        if (!used[k])
            throw std::invalid_argument("mesh.points[" + std::to_string(k) +
                                        "] belongs to no triangle (compact the node set)");
    auto check_nodes = [&](const std::vector<int>& v, const char* name) {
        for (int k : v)
            if (k < 0 || k >= N)
                throw std::invalid_argument(std::string(name) + ": node index " + std::to_string(k) +
                                            " not in [0, " + std::to_string(N) + ")");
    };
    check_nodes(mesh.axis_nodes, "mesh.axis_nodes");
    check_nodes(mesh.bottom_nodes, "mesh.bottom_nodes");
    for (const auto& ed : mesh.surface_edges)
        check_nodes({ed[0], ed[1], ed[2]}, "mesh.surface_edges");
    // Without a u_z condition the axial translation is a zero-energy mode.
    if (mesh.bottom_nodes.empty())
        throw std::invalid_argument("mesh.bottom_nodes: empty; u_z = 0 must hold somewhere");
}

void EyeSolver::Impl::build_quadrature() {
    const int M = static_cast<int>(mesh.triangles.size());
    const int nq = static_cast<int>(rule->w.size());
    ref.clear();
    for (const auto& p : rule->xi) ref.push_back(p2::shape(p[0], p[1]));
    qx.resize(static_cast<Eigen::Index>(M) * nq, 2);
    qw.resize(static_cast<Eigen::Index>(M) * nq);
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = element_nodes(mesh, e);
        for (int q = 0; q < nq; ++q) {
            const p2::Mapped m = p2::map(X, ref[q]);
            if (!(m.detJ > 0))
                throw std::invalid_argument("mesh.triangles[" + std::to_string(e) +
                                            "]: clockwise or inverted element (det J = " + format_number(m.detJ) +
                                            " at a quadrature point)");
            if (!(m.x(0) > 0))
                throw std::invalid_argument("mesh.triangles[" + std::to_string(e) +
                                            "]: a quadrature point has r <= 0 (element crosses the axis)");
            const Eigen::Index k = static_cast<Eigen::Index>(e) * nq + q;
            qx.row(k) = m.x.transpose();
            qw(k) = rule->w[q] * m.detJ * m.x(0);
        }
    }
}

void EyeSolver::Impl::build_boundary() {
    std::unordered_map<std::uint64_t, std::array<int, 3>> seen;  // key -> (triangle, local, count)
    for (size_t e = 0; e < mesh.triangles.size(); ++e)
        for (int l = 0; l < 3; ++l) {
            const auto& t = mesh.triangles[e];
            auto [it, fresh] = seen.try_emplace(edge_key(t[p2::kEdges[l][0]], t[p2::kEdges[l][1]]),
                                                std::array<int, 3>{static_cast<int>(e), l, 0});
            ++it->second[2];
            (void)fresh;
        }
    for (const auto& [key, v] : seen)
        if (v[2] == 1) boundary.emplace(key, std::array<int, 2>{v[0], v[1]});
    surface.clear();
    for (const auto& ed : mesh.surface_edges) surface.push_back(oriented_boundary_edge(ed, "mesh.surface_edges"));
}

std::array<int, 3> EyeSolver::Impl::oriented_boundary_edge(const std::array<int, 3>& ed, const char* what) const {
    auto it = boundary.find(edge_key(ed[0], ed[1]));
    if (it == boundary.end())
        throw std::invalid_argument(std::string(what) + ": (" + std::to_string(ed[0]) + ", " + std::to_string(ed[1]) +
                                    ") is not a boundary edge of the mesh");
    const auto& t = mesh.triangles[it->second[0]];
    const int* le = p2::kEdges[it->second[1]];
    if (t[le[2]] != ed[2])
        throw std::invalid_argument(std::string(what) + ": mid node " + std::to_string(ed[2]) + " of edge (" +
                                    std::to_string(ed[0]) + ", " + std::to_string(ed[1]) +
                                    ") differs from its triangle's mid node " + std::to_string(t[le[2]]));
    // The triangle is counter-clockwise, so its own direction puts the domain on the left.
    return {t[le[0]], t[le[1]], t[le[2]]};
}

void EyeSolver::Impl::build_dofs() {
    const int n = 2 * static_cast<int>(mesh.points.rows());
    std::vector<char> fixed(n, 0);
    for (int k : mesh.axis_nodes) fixed[2 * k] = 1;
    for (int k : mesh.bottom_nodes) fixed[2 * k + 1] = 1;
    free_index.assign(n, -1);
    free_dofs.clear();
    for (int d = 0; d < n; ++d)
        if (!fixed[d]) {
            free_index[d] = static_cast<int>(free_dofs.size());
            free_dofs.push_back(d);
        }
    if (free_dofs.empty()) throw std::invalid_argument("mesh: every dof is fixed");
}

}  // namespace eyelens
