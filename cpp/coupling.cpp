#include "coupling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "anderson.hpp"
#include "errors.hpp"
#include "timing.hpp"

namespace eyelens {
namespace {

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

namespace {

// "n = 2: 3.1e-01, n = 3: 8.0e-02, ..., n = 40: 2.2e-03 (min 1.0e-03 at n = 31)": what the
// iteration did, for a stop reason that lets the user judge the failure.
std::string history_text(const CouplingHistory& h) {
    const size_t m = h.du.size();
    if (m == 0) return "; no change measured (stopped at n = 1)";
    std::ostringstream os;
    os.precision(2);
    os << std::scientific << "; relative change max(du, dp) by iteration:";
    size_t i_min = 0;
    for (size_t i = 0; i < m; ++i)
        if (std::max(h.du[i], h.dp[i]) < std::max(h.du[i_min], h.dp[i_min])) i_min = i;
    for (size_t i = 0; i < m; ++i) {
        if (m > 9 && i == 3) { os << " ..."; i = m - 5; }
        os << " n = " << i + 2 << ": " << std::max(h.du[i], h.dp[i]) << (i + 1 < m ? "," : "");
    }
    os << " (min " << std::max(h.du[i_min], h.dp[i_min]) << " at n = " << i_min + 2 << ")";
    int halvings = 0;
    for (int k : h.halvings) halvings += k;
    if (halvings) os << "; " << halvings << " step halvings";
    return os.str();
}

// delta fitted to the surface map; a mesh too coarse for the spline is an input problem.
EvenSpline fit_delta(const SurfaceMap& map, const CouplingOptions& opt) {
    try {
        return EvenSpline::fit(map.R, map.delta, opt.knot_spacing, opt.spline_x_max);
    } catch (const std::invalid_argument&) {
        const int n_int = static_cast<int>(std::ceil(opt.spline_x_max / opt.knot_spacing - 1e-9));
        const double x_end = n_int * opt.knot_spacing;
        const long n_in = std::count_if(map.R.begin(), map.R.end(), [&](double x) { return x >= 0 && x <= x_end; });
        std::ostringstream os;
        os << "mesh: " << n_in << " surface nodes on [0, " << x_end << "] cm are too few for the " << n_int + 2
           << " coefficients of the smoothing spline of H (knot spacing " << opt.knot_spacing
           << " cm); use a finer mesh or a larger knot spacing";
        throw SolverFailure("mesh", os.str());
    }
}

// Before the first iteration: the spline must smooth, not interpolate. With surface nodes
// farther apart than the knot spacing, some coefficients are pinned by a single node and the
// coupled surface may oscillate there: a 0.1 cm mesh (nodes up to 0.046 cm apart) with 0.04 cm
// knots converges at E = 50 to a spurious fixed point with 3x the displacement, while 0.09 cm
// (0.040 cm apart) or 0.045 cm knots give the mesh-converged answer.
void check_spline_resolution(const SurfaceMap& map, const CouplingOptions& opt) {
    fit_delta(map, opt);
    const int n_int = static_cast<int>(std::ceil(opt.spline_x_max / opt.knot_spacing - 1e-9));
    const double x_end = n_int * opt.knot_spacing;
    double prev = 0, gap = 0, where = 0;
    for (double x : map.R) {  // increasing (surface_map checks it)
        if (x > x_end) {
            if (x - prev > gap) { gap = x - prev; where = prev; }
            break;
        }
        if (x - prev > gap) { gap = x - prev; where = prev; }
        prev = x;
    }
    if (gap > opt.knot_spacing * (1 + 1e-9)) {
        std::ostringstream os;
        os << "mesh: surface nodes " << gap << " cm apart at r = " << where << " cm, farther than the knot spacing "
           << opt.knot_spacing << " cm of the smoothing spline of H (it would interpolate instead of smooth); use a "
           << "finer mesh or a knot spacing of at least " << gap << " cm";
        throw SolverFailure("mesh", os.str());
    }
}

}  // namespace

CoupledSolution solve_coupled(const EyeSolver& eye, const OcularSurface& h, const LensPosterior& g,
                              const Thickness& tau, double E_lens, double sigma_lens,
                              const std::vector<double>& lens_grid, const LensOptions& lens_opt,
                              const CouplingOptions& opt, const CouplingProgress& progress) {
    const std::string& method = opt.relaxation;
    if (method != "none" && method != "fixed" && method != "aitken" && method != "anderson")
        throw std::invalid_argument("CouplingOptions.relaxation: expected none, fixed, aitken or anderson");
    if (!(opt.omega > 0 && opt.omega <= 2)) throw std::invalid_argument("CouplingOptions.omega: must lie in (0, 2]");
    const bool safeguarded = method != "none";
    CoupledSolution out;
    const int n_nodes = static_cast<int>(eye.mesh().points.rows());
    // The iterate u = u_base + step: u_base the last accepted iterate, step the (relaxed) step
    // from it, so a safeguard can shorten the step without re-solving anything at u_base.
    Eigen::MatrixX2d u = Eigen::MatrixX2d::Zero(n_nodes, 2);
    Eigen::MatrixX2d u_base = u, step = u, res_prev;
    SurfaceMap map = surface_map(eye, h, u);
    check_spline_resolution(map, opt);  // refuse a mesh too coarse for the spline before any work
    Surface H{&h, nullptr};
    std::vector<double> p_prev;
    const double omega_max = method == "anderson" ? std::min(opt.omega, 1.0) : opt.omega;
    double omega = omega_max;  // relaxation factor now (Aitken: dynamic; Anderson: its beta)
    AndersonMixer anderson(opt.anderson_depth, omega);
    double change_min = INFINITY;
    int rejected = 0;  // halvings of the current step
    int halvings = 0;  // all halvings so far
    double trust = INFINITY;  // largest step of a safeguarded method [cm], set at n = 1
    double mark = INFINITY;   // the change when the best change last halved, and at which n
    int n_mark = 0;
    // The lens solver's tolerances, tightened when the iteration stagnates: p = tension x
    // curvature, and the tension of a stiff lens is E tau times a strain ~1e-3 that the ODE
    // resolves to rtol, so its noise is ~rtol / strain relative and can exceed eps.
    LensOptions lens_tol = lens_opt;
    auto stop = [&](const std::string& why) { out.stop_reason = why + history_text(out.history); };
    // Halve the step from u_base; the surface map stays increasing (a convex combination of two
    // increasing maps), so only the spline is refitted. Anderson keeps its history: its pairs
    // are differences of the iterates actually evaluated, whatever chose them.
    auto halve_step = [&]() {
        step *= 0.5;
        u = u_base + step;
        out.u = u;
        map = surface_map(eye, h, u);
        out.delta = fit_delta(map, opt);
        omega *= 0.5;
        ++rejected;
        ++halvings;
    };

    for (int n = 1; n <= opt.max_iterations; ++n) {
        out.iterations = n;
        // 1) lens on the smoothed H^{n-1}; where it has no solution, a safeguarded method
        // halves the step that led there.
        auto t0 = Clock::now();
        const int halvings_before = halvings;
        bool lens_ok = false;
        while (!lens_ok) {
            H.delta = out.delta.empty() ? nullptr : &out.delta;
            try {
                out.lens = solve_lens(H, g, tau, E_lens, sigma_lens, lens_grid, lens_tol);
                lens_ok = true;
            } catch (const SolverFailure& e) {
                if (n == 1) throw;  // no lens on the undeformed eye: an input problem, not coupling
                if (!safeguarded || rejected >= opt.max_step_halvings) {
                    stop(std::string("lens: ") + e.what() +
                         (rejected ? " (after " + std::to_string(rejected) + " step halvings)" : ""));
                    break;
                }
                halve_step();
            }
        }
        out.lens_seconds += seconds_since(t0);
        if (!lens_ok) break;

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
        const Eigen::MatrixX2d res = u_tilde - u;
        const double res_norm = max_node_norm(res);

        // 5) changes, measured from n = 2 (NOTES.md S3). du is the residual of the fixed point,
        // not the relaxed step, so a small relaxation factor cannot pass for convergence.
        double du = NAN, dp = NAN;
        if (n >= 2) {
            du = relative(res_norm, max_node_norm(u));
            std::vector<double> diff(L.p.size());
            for (size_t j = 0; j < diff.size(); ++j) diff[j] = L.p[j] - p_prev[j];
            dp = relative(max_abs(diff), max_abs(p_prev));
            out.history.du.push_back(du);
            out.history.dp.push_back(dp);
        }
        if (progress) progress(n, du, dp);
        p_prev = L.p;
        out.history.omega.push_back(0);  // the step's factor, set once it is known
        out.history.halvings.push_back(halvings - halvings_before);
        if (!std::isfinite(res_norm)) {
            stop("diverged: non-finite displacement");
            break;
        }

        if (n >= 2) {
            const double change = std::max(du, dp);
            if (change < opt.eps) {
                out.converged = true;
                out.stop_reason = "converged";
                out.lens_rtol = lens_tol.rtol;
                out.u = u_tilde;  // the last eye solution, consistent with this lens and load
                return out;
            }
            change_min = std::min(change_min, change);
            if (change < 0.5 * mark) {
                mark = change;
                n_mark = n;
            }
            if (n - n_mark >= opt.tighten_after && lens_tol.rtol > opt.min_lens_rtol) {
                const double f = std::max(1e-2, opt.min_lens_rtol / lens_tol.rtol);
                lens_tol.rtol *= f;
                lens_tol.atol *= f;
                n_mark = n;
                mark = change;
            }
            if (n - n_mark >= opt.stall_iterations) {
                std::ostringstream os;
                os << "stalled: the relative change has not halved in " << opt.stall_iterations
                   << " iterations and stays above eps = " << opt.eps << " (best " << change_min << ", lens rtol "
                   << lens_tol.rtol << "; "
                   << (change_min < 1e3 * opt.eps
                           ? "close to eps: the lens solver's noise limits it, loosen solver.eps)"
                           : "far above eps: the iteration does not contract here, try another solver.relaxation "
                             "or a smaller solver.omega)");
                stop(os.str());
                break;
            }
            if (n >= 3 && change > opt.divergence_factor * change_min) {
                std::ostringstream os;
                os << "diverged: relative change " << change << " grew above " << opt.divergence_factor
                   << " x its minimum " << change_min;
                stop(os.str());
                break;
            }
        }

        // The step is accepted: relaxation gives the next one, u^n = u^{n-1} + step.
        u_base = u;
        rejected = 0;
        if (method == "none") {
            step = res;
        } else if (method == "fixed") {
            omega = std::min(2 * omega, omega_max);  // recover from halvings
            step = omega * res;
        } else if (method == "aitken") {
            if (res_prev.size()) {
                const Eigen::MatrixX2d dr = res - res_prev;
                const double dd = dr.squaredNorm();
                if (dd > 0) omega = std::clamp(-omega * (res_prev.cwiseProduct(dr)).sum() / dd, 1e-3, 2.0);
            }
            step = omega * res;
        } else {
            omega = std::min(2 * omega, omega_max);
            anderson.set_beta(omega);
            const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(u.data(), u.size());
            const Eigen::VectorXd gx = Eigen::Map<const Eigen::VectorXd>(u_tilde.data(), u_tilde.size());
            const Eigen::VectorXd next = anderson.update(x, gx);
            step = Eigen::Map<const Eigen::MatrixX2d>(next.data(), n_nodes, 2) - u;
        }
        res_prev = res;
        // Trust region: the lens-eye mismatch max|eta| of the rigid-eye lens bounds what the eye
        // can be asked to do (an infinitely stiff lens imposes its shape: u ~ eta), so no step
        // needs to be longer than a fraction of it. Soft lenses never reach it (u << eta); stiff
        // ones answer the first, rigid-eye pressure with a displacement ~ E_lens tau that
        // overshoots the solution many times.
        if (n == 1 && safeguarded) {
            double eta_max = 0;
            for (size_t j = 0; j < L.eta_r.size(); ++j) eta_max = std::max(eta_max, std::hypot(L.eta_r[j], L.eta_z[j]));
            trust = opt.trust_fraction * eta_max;
        }
        const double step_norm = max_node_norm(step);
        if (step_norm > trust) {
            step *= trust / step_norm;
            if (method != "anderson") omega *= trust / step_norm;  // Aitken needs the factor used
        }

        // 4) H^n = h + delta^n, smoothed (NOTES.md S1); a safeguarded method halves a step whose
        // deformed surface folds over (r -> r + u_r not increasing).
        t0 = Clock::now();
        std::string failure;
        for (;;) {
            failure.clear();
            u = u_base + step;
            if (!u.allFinite()) {
                failure = "diverged: non-finite displacement";
            } else {
                try {
                    map = surface_map(eye, h, u);
                } catch (const SolverFailure& e) {
                    failure = e.what();
                }
            }
            if (failure.empty() || !safeguarded || rejected >= opt.max_step_halvings) break;
            step *= 0.5;
            omega *= 0.5;
            ++rejected;
            ++halvings;
        }
        out.u = u;
        out.history.halvings.back() = halvings - halvings_before;
        out.history.omega.back() = res_norm > 0 ? max_node_norm(step) / res_norm : 1.0;
        if (!failure.empty()) {
            stop(failure + (rejected ? " (after " + std::to_string(rejected) + " step halvings)" : ""));
            break;
        }
        out.delta = fit_delta(map, opt);
        out.spline_seconds += seconds_since(t0);
    }
    if (out.stop_reason.empty()) {
        std::ostringstream os;
        os << "max_iterations: no convergence to eps = " << opt.eps << " in " << opt.max_iterations << " iterations";
        stop(os.str());
    }
    if (out.u.rows() == 0) out.u = u;
    out.lens_rtol = lens_tol.rtol;
    return out;
}

}  // namespace eyelens
