// Stress recovery and point evaluation on the P2 eye mesh (docs/derivations.md D13, D14).
// Stress columns everywhere: (S_rr, S_zz, S_tt, S_rz), MPa.
#pragma once
#include <Eigen/Core>

#include "elasticity.hpp"

namespace eyelens {

// Stresses at every quadrature point (E of the solver: homogeneous value or field).
Eigen::MatrixXd stress_at_quadrature(const EyeSolver& eye, const Eigen::MatrixX2d& u);

// Nodal stresses by r-weighted L2 projection onto continuous P1 (on the reference element,
// i.e. linear in the barycentrics of each curved triangle). The stress of a P2 displacement is
// piecewise linear and discontinuous, so P1 keeps its first-order accuracy without the
// overshoot a P2 projection shows at jumps (the lens edge). The projection only samples
// quadrature points, where r > 0. Mid-edge nodes get the mean of their edge's two vertices,
// so the P2 interpolant of the returned (N, 4) array is exactly the projected P1 field.
Eigen::MatrixXd recover_stresses(const EyeSolver& eye, const Eigen::MatrixX2d& u);

// Evaluate a nodal field (one column per component) at arbitrary points (r, z) by P2
// interpolation. Points within tol * (element diameter) of the mesh are found (curved
// boundaries), points farther outside get NaN; tol in [0, 0.05]. Points on the true curved
// boundary lie off the P2 edges by up to ~1e-3 of the element size on coarse meshes where
// h''' is large (the limbus), and by ~1e-5 at 0.004 cm.
Eigen::MatrixXd evaluate_at_points(const EyeSolver& eye, const Eigen::MatrixXd& nodal,
                                   const Eigen::MatrixX2d& points, double tol = 1e-6);

// Stresses computed directly from the displacement gradient at points (discontinuous across
// elements). E_points: E at each point, or empty for the homogeneous modulus. On the axis
// (r below 1e-8 of the element size) the hoop strain u_r/r is replaced by its limit du_r/dr.
// Points outside get NaN.
Eigen::MatrixXd stress_at_points(const EyeSolver& eye, const Eigen::MatrixX2d& u,
                                 const Eigen::MatrixX2d& points, const Eigen::VectorXd& E_points,
                                 double tol = 1e-6);

// von Mises stress over the full 3x3 axisymmetric tensor (docs/derivations.md D13), row by row.
Eigen::VectorXd von_mises(const Eigen::MatrixXd& S);

}  // namespace eyelens
