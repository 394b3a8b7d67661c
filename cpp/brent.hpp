// Brent's method (zeroin) for a root of a scalar function whose values carry noise (the lens
// shooting function F(Sigma), lens_shooting.cpp). Internal to the lens solver.
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "errors.hpp"
#include "format.hpp"

namespace eyelens::detail {

struct Root {
    double x, f;      // best estimate and F there
    double xc, fc;    // the other end of the final bracket
};

// A root of f in the bracket [a, b] with f(a) = fa, f(b) = fb and fa fb <= 0. f may be +-inf (a
// guard fired): then only its sign is used and the step is a bisection. f carries noise of about
// ftol, so the bracket is only narrowed to ftol/|f'| (at least tol): finer digits are noise; it
// also stops where |f| <= ftol. Throws SolverFailure("no_root") after max_iter evaluations.
template <class Fn>
Root brent(Fn&& f, double a, double fa, double b, double fb, double tol, double ftol, int max_iter) {
    double c = a, fc = fa, d = b - a, e = d;
    double slope = 0;  // |dF/dSigma| from the last bracket secant that stands well above the noise
    for (int it = 0; it <= max_iter; ++it) {
        if ((fb > 0) == (fc > 0) && fb != 0) { c = a; fc = fa; d = e = b - a; }  // keep b, c apart in sign
        if (std::fabs(fc) < std::fabs(fb)) { a = b; b = c; c = a; fa = fb; fb = fc; fc = fa; }
        const bool finite = std::isfinite(fb) && std::isfinite(fc) && std::isfinite(fa);
        if (finite && std::fabs(fb - fc) > 100 * ftol) slope = std::fabs(fb - fc) / std::fabs(b - c);
        const double xtol = slope > 0 ? std::max(tol, ftol / slope) : tol;
        const double tol1 = 0.5 * xtol + 2 * std::numeric_limits<double>::epsilon() * std::fabs(b);
        const double m = 0.5 * (c - b);
        if (std::fabs(m) <= tol1 || std::fabs(fb) <= ftol) return {b, fb, c, fc};
        if (it == max_iter) break;
        if (finite && std::fabs(e) >= tol1 && std::fabs(fa) > std::fabs(fb)) {
            const double sr = fb / fa;
            double p, q;
            if (a == c) {  // secant
                p = 2 * m * sr;
                q = 1 - sr;
            } else {  // inverse quadratic interpolation through a, b, c
                const double qa = fa / fc, rb = fb / fc;
                p = sr * (2 * m * qa * (qa - rb) - (b - a) * (rb - 1));
                q = (qa - 1) * (rb - 1) * (sr - 1);
            }
            if (p > 0) q = -q; else p = -p;
            // Accept the interpolation only if it stays well inside and shrinks fast enough.
            if (2 * p < std::min(3 * m * q - std::fabs(tol1 * q), std::fabs(e * q))) { e = d; d = p / q; }
            else { d = m; e = m; }
        } else {
            d = m; e = m;
        }
        a = b; fa = fb;
        b += std::fabs(d) > tol1 ? d : std::copysign(tol1, m);
        fb = f(b);
    }
    fail("no_root", "Brent's method did not close the bracket [" + format_number(std::min(b, c)) + ", " +
                        format_number(std::max(b, c)) + "] in " + std::to_string(max_iter) + " iterations");
}

}  // namespace eyelens::detail
