#include "coupling.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "errors.hpp"

namespace eyelens {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Linear interpolation of y(x) at xq, x strictly increasing; clamps at the ends.
double interp(const std::vector<double>& x, const std::vector<double>& y, double xq) {
    if (xq <= x.front()) return y.front();
    if (xq >= x.back()) return y.back();
    const size_t i = std::upper_bound(x.begin(), x.end(), xq) - x.begin();
    const double t = (xq - x[i - 1]) / (x[i] - x[i - 1]);
    return y[i - 1] + t * (y[i] - y[i - 1]);
}

double max_node_norm(const Eigen::MatrixX2d& u) {
    return u.rows() ? u.rowwise().norm().maxCoeff() : 0.0;
}

double max_abs(const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m = std::max(m, std::fabs(x));
    return m;
}

// Relative change |a - b| / |b|, with 0/0 = 0 (both unchanged and zero).
double relative(double num, double den) { return den > 0 ? num / den : (num > 0 ? INFINITY : 0.0); }

}  // namespace

SurfaceMap surface_map(const EyeSolver& eye, const OcularSurface& h, const Eigen::MatrixX2d& u) {
    SurfaceMap m;
    const auto& pts = eye.mesh().points;
    for (int i : eye.surface_nodes()) {
        const double r = pts(i, 0);
        const double R = r + u(i, 0);
        // h(R) exists only on [0, R_eye]; nodes pushed beyond it lie far outside the lens.
        if (R >= h.R_eye) break;
        if (!m.R.empty() && !(R > m.R.back())) {
            std::ostringstream os;
            os << "diverged: the deformed surface map r -> r + u_r is not increasing near r = " << r
               << " cm (u_r = " << u(i, 0) << " cm)";
            throw SolverFailure("diverged", os.str());
        }
        // Exact h(r_i) rather than the node's z: the displacement is what the spline smooths.
        m.r.push_back(r);
        m.R.push_back(R);
        m.delta.push_back(h.h(r) + u(i, 1) - h.h(R));
    }
    return m;
}

CoupledSolution solve_coupled(EyeSolver& eye, const OcularSurface& h, const LensPosterior& g,
                              const Thickness& tau, double E_lens, double sigma_lens,
                              const std::vector<double>& lens_grid, const LensOptions& lens_opt,
                              const CouplingOptions& opt, const CouplingProgress& progress) {
    CoupledSolution out;
    const int n_nodes = static_cast<int>(eye.mesh().points.rows());
    Eigen::MatrixX2d u = Eigen::MatrixX2d::Zero(n_nodes, 2);
    Eigen::MatrixX2d res_prev;
    SurfaceMap map = surface_map(eye, h, u);
    Surface H{&h, nullptr};
    std::vector<double> p_prev;
    double omega = opt.relaxation == "none" ? 1.0 : opt.omega;
    double change_min = std::numeric_limits<double>::infinity();

    for (int n = 1; n <= opt.max_iterations; ++n) {
        out.iterations = n;
        // 1) lens on the smoothed H^{n-1}
        auto t0 = Clock::now();
        H.delta = out.delta.empty() ? nullptr : &out.delta;
        try {
            out.lens = solve_lens(H, g, tau, E_lens, sigma_lens, lens_grid, lens_opt);
        } catch (const SolverFailure& e) {
            if (n == 1) throw;  // no lens on the undeformed eye: an input problem, not coupling
            out.stop_reason = std::string("lens: ") + e.what();
            break;
        }
        out.lens_seconds += seconds_since(t0);

        // 2) P_out(r) = p(R_lens) at the eye reference r whose deformed image is R_lens (NOTES 7)
        t0 = Clock::now();
        const LensSolution& L = out.lens;
        out.load_r.resize(L.R.size());
        for (size_t j = 0; j < L.R.size(); ++j) out.load_r[j] = interp(map.R, map.r, L.R[j]);
        out.load_P = L.p;
        out.r_cut = interp(map.R, map.r, L.R_edge);
        // 3) eye solve
        const Eigen::MatrixX2d u_tilde = eye.solve(eye.pressure_load(out.load_r, out.load_P, out.r_cut));
        out.eye_seconds += seconds_since(t0);

        // relaxation: u^n = u^{n-1} + omega (u~ - u^{n-1}); Aitken updates omega from residuals
        const Eigen::MatrixX2d res = u_tilde - u;
        if (opt.relaxation == "aitken" && n >= 2) {
            const Eigen::MatrixX2d dr = res - res_prev;
            const double dd = dr.squaredNorm();
            if (dd > 0) omega = std::clamp(-omega * (res_prev.cwiseProduct(dr)).sum() / dd, 1e-3, 2.0);
        }
        res_prev = res;
        const Eigen::MatrixX2d u_new = u + omega * res;
        out.history.omega.push_back(omega);

        // 5) convergence, measured from n = 2 (NOTES.md S3)
        double du = NAN, dp = NAN;
        if (n >= 2) {
            du = relative(max_node_norm(u_new - u), max_node_norm(u));
            std::vector<double> diff(L.p.size());
            for (size_t j = 0; j < diff.size(); ++j) diff[j] = L.p[j] - p_prev[j];
            dp = relative(max_abs(diff), max_abs(p_prev));
            out.history.du.push_back(du);
            out.history.dp.push_back(dp);
        }
        if (progress) progress(n, du, dp);
        if (!u_new.allFinite()) {
            out.stop_reason = "diverged: non-finite displacement";
            break;
        }
        u = u_new;
        p_prev = L.p;
        out.u = u;

        // 4) H^n = h + delta^n, smoothed (NOTES.md S1)
        t0 = Clock::now();
        try {
            map = surface_map(eye, h, u);
        } catch (const SolverFailure& e) {
            out.stop_reason = e.what();
            break;
        }
        out.delta = EvenSpline::fit(map.R, map.delta, opt.knot_spacing, opt.spline_x_max);
        out.spline_seconds += seconds_since(t0);

        if (n >= 2) {
            const double change = std::max(du, dp);
            if (change < opt.eps) {
                out.converged = true;
                out.stop_reason = "converged";
                break;
            }
            change_min = std::min(change_min, change);
            if (n >= 3 && change > opt.divergence_factor * change_min) {
                std::ostringstream os;
                os << "diverged: relative change " << change << " grew above " << opt.divergence_factor
                   << " x its minimum " << change_min;
                out.stop_reason = os.str();
                break;
            }
        }
    }
    if (out.stop_reason.empty()) out.stop_reason = "max_iterations";
    if (out.u.rows() == 0) out.u = u;
    return out;
}

}  // namespace eyelens
