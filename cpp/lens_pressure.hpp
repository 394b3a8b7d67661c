// Internal to the lens solver: the suction pressure p under the lens (paper Eq p, docs/derivations.md D7)
// from the converged state. E_lens and p in MPa, lengths in cm.
#pragma once
#include "lens.hpp"
#include "lens_ode.hpp"

namespace eyelens::detail {

// From sol.s, sol.T, sol.R on the grid and sol.R_edge, for the lens of ode at Sigma:
//   sol.p    Eq (p) expanded with the chain rule (5.1), at s = 0 its apex limit sol.p0 (5.2);
//   sol.p_edge  the closed-form limit at the edge (5.3);
//   sol.p_fd the paper's p by second-order finite differences in R, for comparison.
// Throws SolverFailure("surface_domain") where the state has left the surface. Its right-hand
// side evaluations are counted in ode.n_rhs.
void suction_pressure(LensOde& ode, double E_lens, double Sigma, LensSolution& sol);

}  // namespace eyelens::detail
