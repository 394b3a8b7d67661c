// The staggered fixed point between lens and eye (paper, "Numerical methods", steps 1-5):
// lens on H^{n-1} -> p^n -> P_out^n -> eye solve -> u^n -> H^n = h + delta^n, until the relative
// changes of u (L-inf over nodes) and p (L-inf on the fixed lens grid) fall below eps.
#pragma once
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "elasticity.hpp"
#include "lens.hpp"

namespace eyelens {

struct CouplingOptions {
    double eps = 1e-6;            // paper: 1e-6
    int max_iterations = 100;     // paper: n = 1..100 (NOTES.md S2)
    // "none": plain fixed point; "fixed": u <- omega u~ + (1-omega) u; "aitken": dynamic omega.
    std::string relaxation = "none";
    double omega = 1.0;           // fixed relaxation factor, or Aitken's first one
    double knot_spacing = 0.04;   // LSQ spline of delta = H - h (NOTES.md S1, K6) [cm]
    double spline_x_max = 0.95;   // fitted range of delta in R [cm]
    double divergence_factor = 1e3;  // stop when the change grows this much above its minimum
};

struct CouplingHistory {
    std::vector<double> du, dp, omega;  // relative changes per iteration (from n = 2), relaxation used
};

struct CoupledSolution {
    LensSolution lens;            // the last lens solve (on H^{n-1})
    Eigen::MatrixX2d u;           // nodal eye displacement u^n
    EvenSpline delta;             // smoothed delta fitted to u^n
    double r_cut = 0;             // eye reference radius of the deformed lens edge
    std::vector<double> load_r, load_P;  // the last P_out samples (r reference, MPa)
    bool converged = false;
    std::string stop_reason;      // "converged", "max_iterations", "diverged: ...", "lens: ..."
    int iterations = 0;
    CouplingHistory history;
    double lens_seconds = 0, eye_seconds = 0, spline_seconds = 0;
};

// Progress callback: (iteration, du, dp); du, dp are NaN at n = 1.
using CouplingProgress = std::function<void(int, double, double)>;

CoupledSolution solve_coupled(EyeSolver& eye, const OcularSurface& h, const LensPosterior& g,
                              const Thickness& tau, double E_lens, double sigma_lens,
                              const std::vector<double>& lens_grid, const LensOptions& lens_opt,
                              const CouplingOptions& opt, const CouplingProgress& progress = {});

// Map the eye surface: for surface nodes sorted by r, R_i = r_i + u_r and the smoothed
// delta_i = h(r_i) + u_z - h(R_i). Throws SolverFailure("diverged") if R_i is not increasing.
struct SurfaceMap {
    std::vector<double> r, R, delta;
};
SurfaceMap surface_map(const EyeSolver& eye, const OcularSurface& h, const Eigen::MatrixX2d& u);

}  // namespace eyelens
