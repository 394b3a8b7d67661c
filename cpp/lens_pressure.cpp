// The suction pressure (lens_pressure.hpp).
#include "lens_pressure.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "errors.hpp"
#include "format.hpp"

namespace eyelens::detail {
namespace {

struct PressureTerms {
    double p;  // Eq (p) evaluated exactly (docs/derivations.md D7.1)
    double Q;  // R s N, the bracket of Eq (p) that the finite difference differentiates
};

PressureTerms pressure_at(LensOde& ode, double C, double r, double T, double R) {
    double dT, dR;
    if (!ode.rhs(r, T, R, dT, dR)) fail("surface_domain", "the solution left the surface at r = " + format_number(r));
    const Jet Hj = ode.H.eval(R);
    const Jet t = ode.tau.eval(r);
    const double w = 1 + Hj.d1 * Hj.d1;
    const double s = Hj.d1 / std::sqrt(w);
    const double s_R = Hj.d2 / (w * std::sqrt(w));
    const double N = C * t.v * T / r;
    const double N_r = C * ((t.d1 * T + t.v * dT) / r - t.v * T / (r * r));
    return {-((s + R * s_R) * N + R * s * N_r / dR) / R, R * s * N};
}

// Derivative at x of the quadratic through (x_k, f_k), k = 0..2.
double quad_derivative(const double x[3], const double f[3], double at) {
    double d = 0;
    for (int k = 0; k < 3; ++k) {
        const int i = (k + 1) % 3, j = (k + 2) % 3;
        d += f[k] * ((at - x[i]) + (at - x[j])) / ((x[k] - x[i]) * (x[k] - x[j]));
    }
    return d;
}

// The paper's p: -(1/R) dQ/dR by second-order differences in R (centred inside, one-sided at the
// edge). At R = 0, -(1/R) dQ/dR = -2 dQ/d(R^2), differenced one-sided in R^2 (Q is even in R).
std::vector<double> pressure_fd(const std::vector<double>& R, const std::vector<double>& Q) {
    const size_t n = R.size();
    std::vector<double> p(n);
    for (size_t i = 1; i < n; ++i) {
        const size_t c = std::min(std::max<size_t>(i, 1), n - 2);  // centre of the 3-point stencil
        const double x[3] = {R[c - 1], R[c], R[c + 1]}, f[3] = {Q[c - 1], Q[c], Q[c + 1]};
        p[i] = -quad_derivative(x, f, R[i]) / R[i];
    }
    const double w[3] = {0, R[1] * R[1], R[2] * R[2]}, f[3] = {Q[0], Q[1], Q[2]};
    p[0] = -2 * quad_derivative(w, f, 0.0);
    return p;
}

}  // namespace

void suction_pressure(LensOde& ode, double E_lens, double Sigma, LensSolution& sol) {
    const double sigma_lens = ode.sigma, R_ref = ode.g.R_lens;
    const double C = E_lens / (1 - sigma_lens * sigma_lens);
    const size_t n = sol.s.size();
    sol.p.resize(n);
    std::vector<double> Q(n, 0.0);
    for (size_t i = 1; i < n; ++i) {
        const PressureTerms pt = pressure_at(ode, C, sol.s[i], sol.T[i], sol.R[i]);
        sol.p[i] = pt.p;
        Q[i] = pt.Q;
    }
    const double tau0 = ode.tau.eval(0).v, H2_0 = ode.H.eval(0).d2;
    sol.p0 = -2 * E_lens * tau0 * (Sigma - 1) * H2_0 / (1 - sigma_lens);
    sol.p[0] = sol.p0;
    const double eta_e = sol.R_edge - R_ref;
    const Jet He = ode.H.eval(sol.R_edge);
    sol.p_edge = -(He.d1 / std::sqrt(1 + He.d1 * He.d1)) * E_lens * ode.tau.eval(R_ref).v * eta_e /
                 (R_ref * (R_ref - sigma_lens * eta_e));
    sol.p_fd = pressure_fd(sol.R, Q);
}

}  // namespace eyelens::detail
