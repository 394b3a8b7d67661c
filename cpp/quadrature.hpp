// Quadrature rules on the reference triangle {(xi, eta): xi, eta >= 0, xi + eta <= 1} and on
// [0, 1]. Every triangle rule has all points strictly inside and positive weights, so the
// r-weighted axisymmetric forms never evaluate the hoop term u_r/r on the axis r = 0.
#pragma once
#include <array>
#include <vector>

namespace eyelens {

struct TriangleRule {
    int degree = 0;                           // polynomials up to this degree are exact
    std::vector<std::array<double, 2>> xi;    // (xi, eta)
    std::vector<double> w;                    // weights, summing to 1/2 (the reference area)
};

// Symmetric rules of degree 4 (6 points), 5 (7), 6 (12) and 8 (16); any other degree throws
// std::invalid_argument naming the supported ones.
const TriangleRule& triangle_rule(int degree);

struct LineRule {
    std::vector<double> t, w;                 // nodes in (0, 1), weights summing to 1
};

// n-point Gauss-Legendre rule on [0, 1], exact for polynomials of degree 2n - 1.
LineRule gauss_legendre(int n);

}  // namespace eyelens
