// The Maki-Ross lens (paper Eqs odeT, odeRl, p): singular IVP for (T, R_lens) integrated with
// CVODE from a series start, shooting on Sigma = R_lens'(0), exact suction pressure.
// Lengths in cm (tau too), E_lens and p in MPa. T has units of length (docs/derivations.md D4.1).
#pragma once
#include <string>
#include <vector>

#include "lens_shape.hpp"
#include "surface.hpp"

namespace eyelens {

// CVODE method. The lens IVP is non-stiff away from r = 0, so Adams with fixed-point iteration
// needs no Jacobian; the Newton variants are kept for comparison (bench/lens_speed.py).
enum class LensIntegrator { AdamsFixedPoint, AdamsNewton, BdfNewton };

struct LensOptions {
    double rtol = 1e-10;          // CVODE relative tolerance
    // CVODE absolute tolerance [cm]. T ~ 0.01 r0 at the start, and its relative error there
    // shifts Sigma (the regular mode is ~r), so atol must stay far below rtol * 0.01 * r0.
    double atol = 1e-16;
    double r0 = 1e-4;             // series start (docs/derivations.md D5)
    double sigma_lo = 0.95;       // initial shooting bracket, expanded if it does not bracket
    double sigma_hi = 1.05;
    double shoot_tol = 1e-13;     // tolerance on Sigma
    // Brent also stops when |T(R_lens_ref)| <= residual_tol [cm]. 0 means rtol * R_lens_ref:
    // CVODE's error norm is dominated by R ~ R_lens, so T(R_lens_ref) carries a step-sequence
    // jitter of that size and Sigma cannot be pinned down further (tests/test_lens.py).
    double residual_tol = 0;
    int max_shoot_iterations = 100;
    int max_bracket_expansions = 6;   // each doubles the distance of the failing end from 1
    long max_steps = 100000;          // CVODE internal steps per integration
    // A shot whose R_lens reaches a point where |H'| >= max_surface_slope (100: 89.4 deg, just
    // short of the average sclera's vertical tangent at R_eye) has left the surface.
    double max_surface_slope = 100;
    LensIntegrator integrator = LensIntegrator::AdamsFixedPoint;
};

struct LensSolution {
    double Sigma = 0;
    int shoot_iterations = 0;
    long rhs_evaluations = 0;
    double residual = 0;          // T(R_lens_ref) at the returned Sigma [cm]
    // On the caller's reference grid s (which must start at 0 and end at R_lens):
    std::vector<double> s, R, T, eta_r, eta_z, eta_n, p, p_fd;
    double p0 = 0, p_edge = 0;    // closed-form limits (docs/derivations.md D7.2, D7.3)
    double R_edge = 0;            // deformed edge R_lens(R_lens_ref)
};

// Solve the lens on surface H. Throws SolverFailure (kind "no_root", "surface_domain",
// "integration") when no trustworthy Sigma exists, std::invalid_argument on bad input.
LensSolution solve_lens(const Surface& H, const LensPosterior& g, const Thickness& tau,
                        double E_lens, double sigma_lens, const std::vector<double>& grid,
                        const LensOptions& opt = {});

// How one integration of the IVP ended.
enum class ShotEnd {
    Reached,      // r reached R_lens_ref
    LeftSurface,  // R_lens reached R_eye or |H'| >= max_surface_slope: Sigma too large
    Folded,       // R_lens' reached 0 (radial strain -1): Sigma too small
};

// One integration of the IVP at a given Sigma (no shooting), for tests and benchmarks.
// T and R are filled at the grid points up to where the integration stopped.
struct LensShot {
    ShotEnd end = ShotEnd::Reached;
    double r_end = 0;             // where the integration stopped
    double F = 0;                 // T(r_end); the shooting function when end == Reached
    long rhs_evaluations = 0;
    long steps = 0;
    std::vector<double> s, T, R;
};

// Throws SolverFailure("integration") if CVODE fails for a reason other than the guards above.
LensShot shoot_lens(const Surface& H, const LensPosterior& g, const Thickness& tau,
                    double sigma_lens, double Sigma, const std::vector<double>& grid,
                    const LensOptions& opt = {});

}  // namespace eyelens
