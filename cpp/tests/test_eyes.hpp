// Test eyes and meshes for the C++ unit tests, built here so that the tests do not depend on
// the Python geometry and mesh modules.
#pragma once
#include <cmath>

#include "elasticity.hpp"
#include "surface.hpp"

namespace eyelens::testing {

// The paper's average eye in C2 mode (docs/derivations.md D1), built here from the primary
// parameters so that this test does not depend on the Python geometry module.
inline OcularSurface c2_eye(double K_c = 0.775, double e2 = 0.32, double R_s = 1.2) {
    const double b_c = (1 - e2) * K_c, a_c = std::sqrt(K_c * b_c), k = b_c * b_c / (a_c * a_c);
    const double z_s = -0.377 - std::sqrt(R_s * R_s - 0.75 * 0.75);
    const double rc = 0.5, rs = 0.7, A = rc - rs, B = rs - rc;
    const double q = b_c * b_c - k * rc * rc;
    const double c0 = -b_c + std::sqrt(q), c1 = -k * rc / std::sqrt(q),
                 c2 = -k / std::sqrt(q) - k * k * rc * rc / std::pow(q, 1.5);
    const double sq = std::sqrt(R_s * R_s - rs * rs);
    const double s0 = z_s + sq, s1 = -rs / sq, s2 = -R_s * R_s / (sq * sq * sq);
    const double l1 = c0 / (A * A * A), l2 = (c1 - 3 * A * A * l1) / (A * A * A),
                 l3 = (c2 - 6 * A * l1 - 6 * A * A * l2) / (2 * A * A * A);
    const double l4 = s0 / (B * B * B), l5 = (s1 - 3 * B * B * l4) / (B * B * B),
                 l6 = (s2 - 6 * B * l4 - 6 * B * B * l5) / (2 * B * B * B);
    return OcularSurface{a_c, b_c, rc, rs, {l1, l2, l3, l4, l5, l6}, z_s, R_s, 1.2};
}

// The 6-node triangles of a structured ni x nj cell grid whose nodes (a half-step grid of
// 2 ni + 1 by 2 nj + 1) are numbered row by row: two counter-clockwise triangles per cell,
// split along the diagonal (I, J)-(I+2, J+2).
inline void add_structured_triangles(P2Mesh& mesh, int ni, int nj) {
    const int stride = 2 * ni + 1;
    auto id = [&](int i, int j) { return j * stride + i; };
    for (int j = 0; j < nj; ++j)
        for (int i = 0; i < ni; ++i) {
            const int I = 2 * i, J = 2 * j;
            mesh.triangles.push_back({id(I, J), id(I + 2, J), id(I + 2, J + 2), id(I + 1, J), id(I + 2, J + 1),
                                      id(I + 1, J + 1)});
            mesh.triangles.push_back({id(I, J), id(I + 2, J + 2), id(I, J + 2), id(I + 1, J + 1), id(I + 1, J + 2),
                                      id(I, J + 1)});
        }
}

}  // namespace eyelens::testing
