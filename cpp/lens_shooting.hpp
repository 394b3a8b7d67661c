// Internal to the lens solver: shooting on Sigma = R_lens'(0). Each shot starts the singular
// IVP at r0 from the series and integrates it with CVODE to R_lens_ref; F(Sigma) =
// T(R_lens_ref; Sigma) increases with Sigma (docs/derivations.md D6), and a shot stopped by a guard
// counts as +inf (it left the usable surface: too much stretch) or -inf (it folded). Lengths cm.
#pragma once
#include <vector>

#include "lens.hpp"
#include "lens_cvode.hpp"
#include "lens_ode.hpp"

namespace eyelens::detail {

// The first R at which |H'(R)| >= slope_max (or H' is not finite), just inside R_eye if none.
double steep_point(const Surface& H, double slope_max);

// Everything one solve needs: the ODE, the series and CVODE. Keeps references to H, g, tau
// and o, which must outlive it.
struct Shooter {
    LensOde ode;
    Series series;
    Cvode cvode;
    const LensOptions& opt;
    double R_ref;

    Shooter(const Surface& H, const LensPosterior& g, const Thickness& tau, double sigma, const LensOptions& o);

    // One shot at Sigma with T, R at the grid points (0, before r0 from the series, then from
    // CVODE up to where the shot stopped); an empty grid asks for the end state only.
    LensShot shoot(double Sigma, const std::vector<double>& grid);
    // F(Sigma) with the guards mapped to +-inf; adds the shot's rhs evaluations to rhs and one
    // to shots.
    double F(double Sigma, long& rhs, int& shots);
};

// The Sigma with F(Sigma) = 0: the bracket [opt.sigma_lo, opt.sigma_hi] expanded about 1 until F
// changes sign, then Brent, stopped at opt.shoot_tol or where |F| <= the residual tolerance
// (LensOptions::residual_tol). Throws SolverFailure "no_root" (no sign change, or Brent did not
// converge) or "surface_domain" (F changes sign only between shots stopped by the guards).
double find_sigma(Shooter& sh, long& rhs, int& shots);

}  // namespace eyelens::detail
