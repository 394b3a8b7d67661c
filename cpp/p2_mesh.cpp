#include "p2_mesh.hpp"

#include <stdexcept>
#include <string>

namespace eyelens {

void check_triangles(const std::vector<std::array<int, 6>>& triangles, Eigen::Index n_nodes) {
    const std::string N = std::to_string(n_nodes);
    for (size_t e = 0; e < triangles.size(); ++e) {
        const auto& t = triangles[e];
        for (int i = 0; i < 6; ++i) {
            if (t[i] < 0 || t[i] >= n_nodes)
                throw std::invalid_argument("mesh.triangles[" + std::to_string(e) + "]: node index " +
                                            std::to_string(t[i]) + " not in [0, " + N + ")");
            for (int j = 0; j < i; ++j)
                if (t[j] == t[i])
                    throw std::invalid_argument("mesh.triangles[" + std::to_string(e) + "]: repeated node " +
                                                std::to_string(t[i]));
        }
    }
}

void check_nodal_rows(const P2Mesh& mesh, Eigen::Index rows, const char* name) {
    if (rows != mesh.points.rows())
        throw std::invalid_argument(std::string(name) + ": expected " + std::to_string(mesh.points.rows()) +
                                    " rows (one per node)");
}

Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jacobian_determinants(
    const Eigen::MatrixX2d& points, const std::vector<std::array<int, 6>>& triangles,
    const std::vector<std::array<double, 2>>& xi) {
    check_triangles(triangles, points.rows());
    std::vector<p2::Shape> shapes;
    for (const auto& p : xi) shapes.push_back(p2::shape(p[0], p[1]));
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> det(triangles.size(), xi.size());
    for (size_t e = 0; e < triangles.size(); ++e) {
        const p2::Nodes X = element_values(points, triangles[e]);
        for (size_t q = 0; q < shapes.size(); ++q) det(e, q) = p2::jacobian(X, shapes[q]).determinant();
    }
    return det;
}

}  // namespace eyelens
