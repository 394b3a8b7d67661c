// Internal to the lens solver (lens*.cpp): the right-hand side of the Maki-Ross lens IVP,
// Eqs (odeT), (odeRl) with y = (T, R_lens), its domain guards, and the start-up series at r0
// (docs/derivations.md D5.2). r is the reference radius, R = R_lens the deformed one, T a length; all cm.
// Inline: CVODE calls the right-hand side millions of times.
#pragma once
#include <cmath>

#include "lens_shape.hpp"
#include "surface.hpp"

namespace eyelens::detail {

// ---------------------------------------------------------------------------------------------
// The right-hand side and its domain guards.
enum class Guard { None, SurfaceDomain, PosteriorDomain };

struct LensOde {
    const Surface& H;
    const LensPosterior& g;
    const Thickness& tau;
    double sigma;
    double R_eye;        // H exists on [0, R_eye)
    double R_steep;      // where |H'| first reaches max_surface_slope (<= R_eye): the guard
    double r_posterior;  // g exists on [0, sqrt(K b))
    long n_rhs = 0;
    Guard guard = Guard::None;

    // G = sqrt(1 + g'(r)^2) / sqrt(1 + H'(R)^2); false where g or H is undefined.
    bool metric(double r, double R, double& G) {
        if (!(r < r_posterior)) { guard = Guard::PosteriorDomain; return false; }
        if (!(R < R_eye) || !(R > -R_eye)) { guard = Guard::SurfaceDomain; return false; }
        const double g1 = g.eval(r).d1;
        const double H1 = H.eval(R).d1;
        if (!std::isfinite(H1)) { guard = Guard::SurfaceDomain; return false; }
        G = std::sqrt((1 + g1 * g1) / (1 + H1 * H1));
        return true;
    }

    bool rhs(double r, double T, double R, double& dT, double& dR) {
        ++n_rhs;
        double G;
        if (!metric(r, R, G)) return false;
        const Jet t = tau.eval(r);
        dT = (sigma * T + (1 - sigma * sigma) * (R - r)) * G / r - t.d1 / t.v * T;
        dR = (T + (1 + sigma) * r - sigma * R) * G / r;
        return true;
    }

    // r R_lens'/G: R_lens' changes sign with it, and it needs no surface evaluation.
    double fold_indicator(double r, double T, double R) const { return T + (1 + sigma) * r - sigma * R; }
};

// ---------------------------------------------------------------------------------------------
// Start-up series R = Sigma r + R2 r^2 + R3 r^3, T = A r + T2 r^2 + T3 r^3 (docs/derivations.md D5.2). The
// cubic coefficients include the t1 = tau'(0)/tau(0) terms (same substitution, carried one
// order further): 8 R3 = (3-s) gam Sigma + (gam - t2) A + (2+s) t1^2 A / 3.
struct Series {
    double sigma, kappa_g, kappa_H, t1, t2;

    Series(const Surface& H, const LensPosterior& g, const Thickness& tau, double sigma_) : sigma(sigma_) {
        kappa_g = -g.eval(0).d2;
        kappa_H = -H.eval(0).d2;
        const Jet t = tau.eval(0);
        t1 = t.d1 / t.v;
        t2 = t.d2 / t.v - t1 * t1;  // (tau'/tau)'(0)
    }

    void at(double Sigma, double r, double& T, double& R) const {
        const double A = (1 + sigma) * (Sigma - 1);
        const double gam = 0.5 * (kappa_g * kappa_g - Sigma * Sigma * kappa_H * kappa_H);
        const double R2 = -t1 * A / 3, T2 = (2 + sigma) * R2;
        const double R3 = ((3 - sigma) * gam * Sigma + (gam - t2) * A + (2 + sigma) * t1 * t1 * A / 3) / 8;
        const double T3 = (3 + sigma) * R3 - gam * Sigma;
        R = r * (Sigma + r * (R2 + r * R3));
        T = r * (A + r * (T2 + r * T3));
    }
};

}  // namespace eyelens::detail
