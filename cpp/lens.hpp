// The Maki-Ross lens (paper Eqs odeT, odeRl, p): singular IVP for (T, R_lens) integrated with
// CVODE from a series start, shooting on Sigma = R_lens'(0), exact suction pressure.
// Lengths in cm (tau too), E_lens and p in MPa. T has units of length (NOTES.md 4.1).
#pragma once
#include <vector>

#include "lens_shape.hpp"
#include "surface.hpp"

namespace eyelens {

struct LensOptions {
    double rtol = 1e-10;          // CVODE relative tolerance
    double atol = 1e-13;          // CVODE absolute tolerance (T and R are O(0.01..1) cm)
    double r0 = 1e-4;             // series start (NOTES.md 4.3)
    double sigma_lo = 0.95;       // initial shooting bracket, expanded if it does not bracket
    double sigma_hi = 1.05;
    double shoot_tol = 1e-13;     // tolerance on Sigma
    int max_shoot_iterations = 100;
};

struct LensSolution {
    double Sigma = 0;
    int shoot_iterations = 0;
    long rhs_evaluations = 0;
    double residual = 0;          // T(R_lens_ref) at the returned Sigma [cm]
    // On the caller's reference grid s (which must start at 0 and end at R_lens):
    std::vector<double> s, R, T, eta_r, eta_z, eta_n, p, p_fd;
    double p0 = 0, p_edge = 0;    // closed-form limits (NOTES.md 5.2, 5.3)
    double R_edge = 0;            // deformed edge R_lens(R_lens_ref)
};

// Solve the lens on surface H. Throws SolverFailure (kind "no_root", "surface_domain",
// "integration") when no trustworthy Sigma exists.
LensSolution solve_lens(const Surface& H, const LensPosterior& g, const Thickness& tau,
                        double E_lens, double sigma_lens, const std::vector<double>& grid,
                        const LensOptions& opt = {});

}  // namespace eyelens
