// The 6-node isoparametric triangle: node order v0 v1 v2 m01 m12 m20, reference vertices
// (0,0), (1,0), (0,1), barycentrics L0 = 1 - xi - eta, L1 = xi, L2 = eta. The same quadratic
// shape functions map the reference triangle onto the (possibly curved) element, so an edge
// whose mid node is off the chord is a parabola through its three nodes.
#pragma once
#include <Eigen/Core>
#include <Eigen/LU>
#include <array>

namespace eyelens::p2 {

using Nodes = Eigen::Matrix<double, 6, 2>;   // (r, z) of the six nodes

// The three edges as local nodes (vertex, vertex, mid), each in the element's direction.
constexpr int kEdges[3][3] = {{0, 1, 3}, {1, 2, 4}, {2, 0, 5}};

struct Shape {
    Eigen::Matrix<double, 6, 1> N;           // shape functions
    Eigen::Matrix<double, 6, 2> dN;          // d/dxi, d/deta
};

inline Shape shape(double xi, double eta) {
    const double L0 = 1 - xi - eta, L1 = xi, L2 = eta;
    Shape s;
    s.N << L0 * (2 * L0 - 1), L1 * (2 * L1 - 1), L2 * (2 * L2 - 1), 4 * L0 * L1, 4 * L1 * L2, 4 * L2 * L0;
    // dL0 = (-1, -1), dL1 = (1, 0), dL2 = (0, 1).
    s.dN << -(4 * L0 - 1), -(4 * L0 - 1),
            4 * L1 - 1, 0,
            0, 4 * L2 - 1,
            4 * (L0 - L1), -4 * L1,
            4 * L2, 4 * L1,
            -4 * L2, 4 * (L0 - L2);
    return s;
}

// The Jacobian d(r,z)/d(xi,eta) of the element map at one reference point: J(i, k) = d x_i / d xi_k.
inline Eigen::Matrix2d jacobian(const Nodes& X, const Shape& s) { return X.transpose() * s.dN; }

// Geometry at one reference point: position, Jacobian d(r,z)/d(xi,eta), its determinant and
// the physical gradients of the shape functions (columns d/dr, d/dz).
struct Mapped {
    Eigen::Vector2d x;
    Eigen::Matrix2d J;
    double detJ;
    Eigen::Matrix<double, 6, 2> dNdx;
};

inline Mapped map(const Nodes& X, const Shape& s) {
    Mapped m;
    m.x = X.transpose() * s.N;
    m.J = jacobian(X, s);
    m.detJ = m.J.determinant();
    m.dNdx = s.dN * m.J.inverse();
    return m;
}

// Barycentric coordinates (L0, L1, L2) of a reference point.
inline std::array<double, 3> barycentric(double xi, double eta) { return {1 - xi - eta, xi, eta}; }

}  // namespace eyelens::p2
