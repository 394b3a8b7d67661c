// The P2 mesh of the meridian section (r, z), lengths in cm, as produced by eyelens.mesh, and
// the gathering of one element's nodes. No assumption on the node order (corner vertices
// first or not).
#pragma once
#include <Eigen/Core>
#include <array>
#include <vector>

#include "p2_element.hpp"

namespace eyelens {

struct P2Mesh {
    Eigen::MatrixX2d points;                        // (r, z) of every node
    std::vector<std::array<int, 6>> triangles;      // v0 v1 v2 m01 m12 m20, counter-clockwise
    std::vector<std::array<int, 3>> surface_edges;  // Gamma_out: (v0, v1, mid), ordered by r
    std::vector<int> axis_nodes;                    // Gamma_in,v: u_r = 0
    std::vector<int> bottom_nodes;                  // Gamma_in,h: u_z = 0
};

// The rows of a two-column nodal field (coordinates (r, z), displacements (u_r, u_z)) at the
// six nodes of triangle t, in element order. The indices must be valid.
inline p2::Nodes element_values(const Eigen::MatrixX2d& nodal, const std::array<int, 6>& t) {
    p2::Nodes X;
    for (int i = 0; i < 6; ++i) X.row(i) = nodal.row(t[i]);
    return X;
}
inline p2::Nodes element_nodes(const P2Mesh& mesh, int e) { return element_values(mesh.points, mesh.triangles[e]); }

// A nodal field has one row per mesh node; else std::invalid_argument naming the field.
void check_nodal_rows(const P2Mesh& mesh, Eigen::Index rows, const char* name);

// Every node index of triangles lies in [0, n_nodes) and no triangle repeats a node; else
// std::invalid_argument naming the first offending triangle ("mesh.triangles[e]: ...").
void check_triangles(const std::vector<std::array<int, 6>>& triangles, Eigen::Index n_nodes);

// det d(r, z)/d(xi, eta) of the isoparametric map of every triangle (rows) at every reference
// point (xi, eta) (columns): positive everywhere on a valid curved element, and integrated
// over the reference triangle it is the element's area [cm^2]. Checks the triangles as
// check_triangles does.
Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jacobian_determinants(
    const Eigen::MatrixX2d& points, const std::vector<std::array<int, 6>>& triangles,
    const std::vector<std::array<double, 2>>& xi);

}  // namespace eyelens
