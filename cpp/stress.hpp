// Stress recovery and point evaluation on the P2 eye mesh (NOTES.md 6, S7-S9).
#pragma once
#include <Eigen/Core>

#include "elasticity.hpp"

namespace eyelens {

// Nodal stresses (S_rr, S_zz, S_tt, S_rz) by r-weighted L2 projection onto continuous
// elements; at r = 0 the hoop strain u_r/r is replaced by its limit du_r/dr.
Eigen::MatrixXd recover_stresses(const EyeSolver& eye, const Eigen::MatrixX2d& u);

// Evaluate a nodal field (one column per component) at arbitrary points (r, z) of the
// reference domain; points outside get NaN (callers must only pass inside points).
Eigen::MatrixXd evaluate_at_points(const EyeSolver& eye, const Eigen::MatrixXd& nodal,
                                   const Eigen::MatrixX2d& points);

// von Mises stress over the full 3x3 axisymmetric tensor (NOTES.md S9), row by row.
Eigen::VectorXd von_mises(const Eigen::MatrixXd& S);

}  // namespace eyelens
