// Maki-Ross lens: series start at r0, CVODE integration of (T, R_lens) to R_lens_ref, Brent
// shooting on Sigma, and the suction pressure p evaluated exactly from the ODE state.
//
// Steps (paper Sec. "Mechanics of the contact lens", NOTES.md 4-5):
//   1. start the singular IVP at r0 from the cubic series of NOTES.md 4.3;
//   2. integrate with CVODE (Adams, fixed-point corrector by default); root functions stop a shot
//      where the lens leaves the usable surface (R_lens reaches R_eye, or |H'| reaches
//      max_surface_slope) or folds (R_lens' = 0), each with a sign for the shooting;
//   3. Brent on F(Sigma) = T(R_lens_ref; Sigma) inside an expanding bracket, stopped at the
//      resolution that the integration noise in F allows;
//   4. at the root, one more integration with CVODE's dense output at the caller's grid;
//   5. p from Eq (p) expanded with the chain rule (NOTES.md 5.1), its closed-form limits at the
//      apex and at the edge (5.2, 5.3), and the paper's finite-difference p for comparison.
#include "lens.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <utility>

#include "errors.hpp"
#include "format.hpp"

namespace eyelens {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// CVodeGetReturnFlagName allocates its answer.
std::string flag_name(int flag) {
    char* c = CVodeGetReturnFlagName(flag);
    std::string out = c ? c : "unknown flag";
    free(c);
    return out;
}

[[noreturn]] void bad_input(const std::string& msg) { throw std::invalid_argument("solve_lens: " + msg); }

// ---------------------------------------------------------------------------------------------
// The right-hand side of Eqs (odeT), (odeRl) with y = (T, R_lens), and its domain guards.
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
// Start-up series R = Sigma r + R2 r^2 + R3 r^3, T = A r + T2 r^2 + T3 r^3 (NOTES.md 4.3). The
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

// ---------------------------------------------------------------------------------------------
// CVODE, set up once per solve and re-initialised for every shot.
int cv_rhs(realtype r, N_Vector y, N_Vector ydot, void* user) {
    auto* ode = static_cast<LensOde*>(user);
    const double* Y = N_VGetArrayPointer(y);
    double* D = N_VGetArrayPointer(ydot);
    // A positive return is recoverable: CVODE retries with a smaller step, which keeps trial
    // stages that overshoot R_eye from ending a shot whose solution stays on the surface.
    return ode->rhs(r, Y[0], Y[1], D[0], D[1]) ? 0 : 1;
}

// Roots: R_lens' -> 0 (fold) and R_lens -> R_steep (edge of the usable surface).
int cv_roots(realtype r, N_Vector y, realtype* gout, void* user) {
    auto* ode = static_cast<LensOde*>(user);
    const double* Y = N_VGetArrayPointer(y);
    gout[0] = ode->fold_indicator(r, Y[0], Y[1]);
    gout[1] = ode->R_steep - Y[1];
    return 0;
}

void cv_silent(int, const char*, const char* function, char* msg, void* user) {
    *static_cast<std::string*>(user) = std::string(function) + ": " + msg;
}

class Cvode {
public:
    Cvode(LensOde& ode, const LensOptions& opt) : ode_(ode), max_steps_(opt.max_steps) {
        if (SUNContext_Create(nullptr, &ctx_) != 0) fail("integration", "SUNContext_Create failed");
        y_ = N_VNew_Serial(2, ctx_);
        dky_ = N_VNew_Serial(2, ctx_);
        const bool adams = opt.integrator != LensIntegrator::BdfNewton;
        mem_ = CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx_);
        if (!y_ || !dky_ || !mem_) { release(); fail("integration", "CVODE could not allocate its memory"); }
        N_VConst(0.0, y_);
        check(CVodeInit(mem_, cv_rhs, opt.r0, y_), "CVodeInit");
        check(CVodeSetErrHandlerFn(mem_, cv_silent, &last_error_), "CVodeSetErrHandlerFn");
        check(CVodeSStolerances(mem_, opt.rtol, opt.atol), "CVodeSStolerances");
        check(CVodeSetUserData(mem_, &ode_), "CVodeSetUserData");
        check(CVodeRootInit(mem_, 2, cv_roots), "CVodeRootInit");
        if (opt.integrator == LensIntegrator::AdamsFixedPoint) {
            nls_ = SUNNonlinSol_FixedPoint(y_, 0, ctx_);
            check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver");
        } else {
            A_ = SUNDenseMatrix(2, 2, ctx_);
            ls_ = SUNLinSol_Dense(y_, A_, ctx_);
            check(CVodeSetLinearSolver(mem_, ls_, A_), "CVodeSetLinearSolver");
        }
    }
    ~Cvode() { release(); }
    Cvode(const Cvode&) = delete;
    Cvode& operator=(const Cvode&) = delete;

    // Integrate from (r0, T0, R0) to r_end, one internal step at a time, and read the state at
    // each of `outs` (ascending, in (r0, r_end]) off CVODE's interpolant. Asking CVODE for
    // r_end on every call keeps its initial-step heuristic (which looks at tout) and hence the
    // whole step sequence independent of the output points.
    void integrate(double Sigma, double r0, double T0, double R0, double r_end,
                   const std::vector<double>& outs, LensShot& shot) {
        double* Y = N_VGetArrayPointer(y_);
        Y[0] = T0; Y[1] = R0;
        check(CVodeReInit(mem_, r0, y_), "CVodeReInit");
        // Never step past R_lens_ref: g is only defined a little beyond it.
        check(CVodeSetStopTime(mem_, r_end), "CVodeSetStopTime");
        const long rhs_before = ode_.n_rhs;
        shot.end = ShotEnd::Reached;
        ode_.guard = Guard::None;
        size_t k = 0;
        for (long step = 0;; ++step) {
            // In CV_ONE_STEP mode CVODE's own step limit applies per call, so enforce it here.
            if (step >= max_steps_)
                fail("integration", "more than " + std::to_string(max_steps_) + " CVODE steps for Sigma = " +
                                        format_number(Sigma) + " (stopped at r = " + format_number(shot.r_end) + " cm)");
            realtype t = r0;
            const int flag = CVode(mem_, r_end, y_, &t, CV_ONE_STEP);
            shot.r_end = t;
            shot.F = Y[0];
            if (flag < 0) { classify_failure(flag, Sigma, t, shot); break; }
            for (; k < outs.size() && outs[k] <= t; ++k) {
                check(CVodeGetDky(mem_, outs[k], 0, dky_), "CVodeGetDky");
                shot.T.push_back(N_VGetArrayPointer(dky_)[0]);
                shot.R.push_back(N_VGetArrayPointer(dky_)[1]);
            }
            if (flag == CV_ROOT_RETURN) {
                int which[2] = {0, 0};
                CVodeGetRootInfo(mem_, which);
                shot.end = which[0] ? ShotEnd::Folded : ShotEnd::LeftSurface;
                break;
            }
            if (flag == CV_TSTOP_RETURN || t >= r_end) break;
        }
        long steps = 0;
        CVodeGetNumSteps(mem_, &steps);
        shot.steps = steps;
        shot.rhs_evaluations = ode_.n_rhs - rhs_before;
    }

private:
    // A failed RHS can only come from a guard, so it means the lens left where g and H exist.
    void classify_failure(int flag, double Sigma, double t, LensShot& shot) {
        const bool rhs_failure = flag == CV_RHSFUNC_FAIL || flag == CV_FIRST_RHSFUNC_ERR ||
                                 flag == CV_REPTD_RHSFUNC_ERR || flag == CV_UNREC_RHSFUNC_ERR;
        if (ode_.guard == Guard::SurfaceDomain && (rhs_failure || flag == CV_TOO_MUCH_WORK ||
                                                   flag == CV_ERR_FAILURE || flag == CV_CONV_FAILURE)) {
            shot.end = ShotEnd::LeftSurface;
            return;
        }
        if (ode_.guard == Guard::PosteriorDomain)
            fail("surface_domain", "the integration reached r = " + format_number(t) +
                                       " cm, outside the lens posterior ellipse (r < " + format_number(ode_.r_posterior) + " cm)");
        fail("integration", std::string("CVODE returned ") + flag_name(flag) + " at r = " + format_number(t) +
                                " cm for Sigma = " + format_number(Sigma) + " (" + last_error_ + ")");
    }

    void check(int flag, const char* what) {
        if (flag != CV_SUCCESS) {
            const std::string msg = std::string(what) + " failed: " + flag_name(flag) + " " + last_error_;
            release();
            fail("integration", msg);
        }
    }

    void release() {
        if (mem_) CVodeFree(&mem_);
        if (nls_) SUNNonlinSolFree(nls_);
        if (ls_) SUNLinSolFree(ls_);
        if (A_) SUNMatDestroy(A_);
        if (y_) N_VDestroy(y_);
        if (dky_) N_VDestroy(dky_);
        if (ctx_) SUNContext_Free(&ctx_);
        mem_ = nullptr; nls_ = nullptr; ls_ = nullptr; A_ = nullptr; y_ = nullptr; dky_ = nullptr; ctx_ = nullptr;
    }

    LensOde& ode_;
    long max_steps_;
    SUNContext ctx_ = nullptr;
    N_Vector y_ = nullptr, dky_ = nullptr;
    void* mem_ = nullptr;
    SUNMatrix A_ = nullptr;
    SUNLinearSolver ls_ = nullptr;
    SUNNonlinearSolver nls_ = nullptr;
    std::string last_error_;
};

// ---------------------------------------------------------------------------------------------
// Input checks shared by solve_lens and shoot_lens.
void check_options(const LensOptions& o, double R_ref) {
    if (!(o.rtol > 0 && o.rtol <= 1e-2)) bad_input("rtol = " + format_number(o.rtol) + " must lie in (0, 1e-2]");
    if (!(o.atol > 0 && o.atol <= 1e-2)) bad_input("atol = " + format_number(o.atol) + " must lie in (0, 1e-2]");
    if (!(o.r0 > 0 && o.r0 <= 0.1 * R_ref)) bad_input("r0 = " + format_number(o.r0) + " must lie in (0, 0.1 R_lens]");
    if (!(o.sigma_lo > 0 && o.sigma_lo < o.sigma_hi && std::isfinite(o.sigma_hi)))
        bad_input("the Sigma bracket [" + format_number(o.sigma_lo) + ", " + format_number(o.sigma_hi) + "] must satisfy 0 < lo < hi");
    if (!(o.shoot_tol > 0)) bad_input("shoot_tol must be > 0");
    if (!(o.max_surface_slope > 0)) bad_input("max_surface_slope must be > 0");
    if (o.max_shoot_iterations < 1 || o.max_bracket_expansions < 0 || o.max_steps < 1)
        bad_input("iteration limits must be positive");
}

void check_grid(const std::vector<double>& s, double R_ref) {
    if (s.size() < 3) bad_input("grid needs at least 3 points, got " + std::to_string(s.size()));
    if (s.front() != 0.0) bad_input("grid must start at 0, got " + format_number(s.front()));
    if (!(std::fabs(s.back() - R_ref) <= 1e-12 * R_ref))
        bad_input("grid must end at R_lens = " + format_number(R_ref) + ", got " + format_number(s.back()));
    for (size_t i = 1; i < s.size(); ++i)
        if (!(s[i] > s[i - 1])) bad_input("grid must be strictly increasing (index " + std::to_string(i) + ")");
}

void check_model(const Surface& H, const LensPosterior& g, double sigma) {
    if (!H.base) bad_input("the surface has no base OcularSurface");
    if (!(sigma >= 0 && sigma < 0.5)) bad_input("sigma_lens = " + format_number(sigma) + " must lie in [0, 0.5)");
    // The regular solution needs H'(0) = 0 exactly (NOTES.md 4.2).
    const double H1 = H.eval(0).d1;
    if (!(std::fabs(H1) <= 1e-12)) bad_input("the surface must be even, H'(0) = " + format_number(H1));
    if (!(g.R_lens < std::sqrt(g.K * g.b)))
        bad_input("R_lens = " + format_number(g.R_lens) + " lies outside the posterior ellipse (radial semi-axis " +
                  format_number(std::sqrt(g.K * g.b)) + ")");
}

// The first R at which |H'(R)| >= slope_max (or H' is not finite), else R_eye. Near a vertical
// tangent (average sclera at R_eye) G ~ 1/|H'| -> 0 and the IVP creeps towards R_eye in ever
// smaller steps; a lens that gets there has left any surface the model describes.
double steep_point(const Surface& H, double slope_max) {
    const double R_eye = H.base->R_eye;
    auto steep = [&](double R) { return !(std::fabs(H.eval(R).d1) < slope_max); };
    // A scan at R_eye/256 (~0.005 cm) then bisection: the surfaces steepen smoothly towards the
    // equator, and the scan costs ~5 us per solve (4000 points cost 40 us, half a shot).
    const int n = 256;
    for (int i = 1; i <= n; ++i) {
        double hi = R_eye * i / n;
        if (!steep(hi)) continue;
        double lo = R_eye * (i - 1) / n;
        for (int k = 0; k < 60; ++k) {
            const double mid = 0.5 * (lo + hi);
            (steep(mid) ? hi : lo) = mid;
        }
        return std::min(lo, R_eye * (1 - 1e-6));
    }
    // A root exactly at R_eye would never be crossed by an accepted step (trial stages beyond it
    // fail and shrink the step), so the guard sits just inside.
    return R_eye * (1 - 1e-6);
}

// Everything one solve needs: the ODE, the series and CVODE.
struct Shooter {
    LensOde ode;
    Series series;
    Cvode cvode;
    const LensOptions& opt;
    double R_ref;

    Shooter(const Surface& H, const LensPosterior& g, const Thickness& tau, double sigma, const LensOptions& o)
        : ode{H, g, tau, sigma, H.base->R_eye, steep_point(H, o.max_surface_slope), std::sqrt(g.K * g.b)},
          series(H, g, tau, sigma), cvode(ode, o), opt(o), R_ref(g.R_lens) {}

    LensShot shoot(double Sigma, const std::vector<double>& grid) {
        LensShot shot;
        std::vector<double> outs;
        for (double s : grid) {
            if (s == 0.0) { shot.s.push_back(0); shot.T.push_back(0); shot.R.push_back(0); continue; }
            if (s > opt.r0) { outs.push_back(s); continue; }
            double T, R;  // before r0 the series is the solution (to O(r0^4))
            series.at(Sigma, s, T, R);
            shot.s.push_back(s); shot.T.push_back(T); shot.R.push_back(R);
        }
        shot.s.insert(shot.s.end(), outs.begin(), outs.end());
        double T0, R0;
        series.at(Sigma, opt.r0, T0, R0);
        cvode.integrate(Sigma, opt.r0, T0, R0, R_ref, outs, shot);
        shot.s.resize(shot.T.size());
        return shot;
    }

    // F(Sigma) with the guards mapped to signs: leaving the surface means too much stretch.
    double F(double Sigma, long& rhs, int& shots) {
        LensShot shot = shoot(Sigma, {});
        rhs += shot.rhs_evaluations;
        ++shots;
        switch (shot.end) {
        case ShotEnd::Reached: return shot.F;
        case ShotEnd::LeftSurface: return kInf;
        case ShotEnd::Folded: return -kInf;
        }
        return shot.F;
    }
};

// ---------------------------------------------------------------------------------------------
// Brent's method (zeroin) on a bracket with f(a) f(b) <= 0. f may be +-inf (a guard fired):
// then only its sign is used and the step is a bisection. F carries step-sequence noise of about
// ftol, so the bracket is only narrowed to ftol/|F'| (at least tol): finer digits are noise.
struct Root {
    double x, f;      // best estimate and F there
    double xc, fc;    // the other end of the final bracket
};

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
    fail("no_root", "Brent's method did not close the bracket [" + format_number(std::min(b, c)) + ", " + format_number(std::max(b, c)) +
                        "] in " + std::to_string(max_iter) + " iterations");
}

std::string shot_word(double f) {
    if (f == kInf) return "R_lens reached the edge of the usable surface";
    if (f == -kInf) return "the lens folded (R_lens' = 0)";
    return "T(R_lens) = " + format_number(f) + " cm";
}

double residual_tol(const LensOptions& o, double R_ref) {
    return o.residual_tol > 0 ? o.residual_tol : o.rtol * R_ref;
}

// Expand [lo, hi] about 1 until F changes sign, or give up with the reason. F increases with
// Sigma (NOTES.md 4.4), so a bracket with F > 0 at both ends is moved down, F < 0 up.
void bracket(Shooter& sh, double& lo, double& flo, double& hi, double& fhi, long& rhs, int& shots) {
    auto brackets = [&] { return (flo <= 0 && fhi >= 0) || (flo >= 0 && fhi <= 0); };
    flo = sh.F(lo, rhs, shots);
    fhi = sh.F(hi, rhs, shots);
    for (int k = 0; k < sh.opt.max_bracket_expansions && !brackets(); ++k) {
        if (flo > 0) {
            hi = lo; fhi = flo;
            lo = std::max(1 - 2 * (1 - lo), 0.5 * lo);
            flo = sh.F(lo, rhs, shots);
        } else {
            lo = hi; flo = fhi;
            hi = 1 + 2 * (hi - 1);
            fhi = sh.F(hi, rhs, shots);
        }
    }
    if (brackets()) return;
    const std::string where = "F(" + format_number(lo) + "): " + shot_word(flo) + "; F(" + format_number(hi) + "): " + shot_word(fhi);
    if (std::isinf(flo) && std::isinf(fhi))
        fail("surface_domain", "every shot left the surface domain, no Sigma bracket found; " + where);
    fail("no_root", "F(Sigma) = T(R_lens; Sigma) does not change sign after " +
                        std::to_string(sh.opt.max_bracket_expansions) + " bracket expansions (" + where +
                        "): the lens cannot conform to this surface");
}

// ---------------------------------------------------------------------------------------------
// Suction pressure.
struct PressureTerms {
    double p;  // Eq (p) evaluated exactly (NOTES.md 5.1)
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

// ---------------------------------------------------------------------------------------------
LensShot shoot_lens(const Surface& H, const LensPosterior& g, const Thickness& tau, double sigma_lens,
                    double Sigma, const std::vector<double>& grid, const LensOptions& opt) {
    check_model(H, g, sigma_lens);
    check_options(opt, g.R_lens);
    if (!grid.empty()) check_grid(grid, g.R_lens);
    if (!(Sigma > 0 && std::isfinite(Sigma))) bad_input("Sigma = " + format_number(Sigma) + " must be > 0");
    Shooter sh(H, g, tau, sigma_lens, opt);
    return sh.shoot(Sigma, grid);
}

LensSolution solve_lens(const Surface& H, const LensPosterior& g, const Thickness& tau, double E_lens,
                        double sigma_lens, const std::vector<double>& grid, const LensOptions& opt) {
    check_model(H, g, sigma_lens);
    check_options(opt, g.R_lens);
    check_grid(grid, g.R_lens);
    if (!(E_lens > 0 && std::isfinite(E_lens))) bad_input("E_lens = " + format_number(E_lens) + " must be > 0");
    const double R_ref = g.R_lens;
    std::vector<double> s_grid = grid;
    s_grid.back() = R_ref;  // equal to within 1e-12 (checked); make the last output the edge itself
    Shooter sh(H, g, tau, sigma_lens, opt);

    // 1-3. Bracket and Brent.
    LensSolution sol;
    long rhs = 0;
    int shots = 0;
    double lo = opt.sigma_lo, hi = opt.sigma_hi, flo, fhi;
    bracket(sh, lo, flo, hi, fhi, rhs, shots);
    auto Fn = [&](double S) { return sh.F(S, rhs, shots); };
    const Root root = brent(Fn, lo, flo, hi, fhi, opt.shoot_tol, residual_tol(opt, R_ref), opt.max_shoot_iterations);
    const double Sigma = root.x;
    if (!std::isfinite(root.f) || !std::isfinite(root.fc))
        fail("surface_domain", "no conforming lens: F(Sigma) = T(R_lens) changes sign only where the shots stop "
                               "reaching the lens edge (Sigma = " + format_number(root.x) + ": " + shot_word(root.f) +
                               "; Sigma = " + format_number(root.xc) + ": " + shot_word(root.fc) +
                               "); the usable surface ends at R = " + format_number(sh.ode.R_steep) +
                               " cm (|H'| >= max_surface_slope = " + format_number(opt.max_surface_slope) + " or R_eye = " +
                               format_number(sh.ode.R_eye) + " cm)");

    // 4. The converged shot again, now with output at the grid (deterministic: same steps, same F).
    LensShot shot = sh.shoot(Sigma, s_grid);
    rhs += shot.rhs_evaluations;
    if (shot.end != ShotEnd::Reached || shot.T.size() != s_grid.size())
        fail("integration", "the final integration at Sigma = " + format_number(Sigma) + " stopped at r = " + format_number(shot.r_end));

    // 5. Outputs on the grid.
    const double C = E_lens / (1 - sigma_lens * sigma_lens);
    const size_t n = s_grid.size();
    sol.Sigma = Sigma;
    sol.shoot_iterations = shots;
    sol.residual = shot.T.back();
    sol.s = s_grid;
    sol.T = shot.T;
    sol.R = shot.R;
    sol.eta_r.resize(n); sol.eta_z.resize(n); sol.eta_n.resize(n); sol.p.resize(n);
    std::vector<double> Q(n, 0.0);
    const long rhs_before = sh.ode.n_rhs;
    for (size_t i = 0; i < n; ++i) {
        const double s = s_grid[i], R = sol.R[i];
        const Jet gj = g.eval(s);
        sol.eta_r[i] = R - s;
        sol.eta_z[i] = H.eval(R).v - gj.v;
        sol.eta_n[i] = (-gj.d1 * sol.eta_r[i] + sol.eta_z[i]) / std::sqrt(1 + gj.d1 * gj.d1);
        if (i == 0) continue;
        const PressureTerms pt = pressure_at(sh.ode, C, s, sol.T[i], R);
        sol.p[i] = pt.p;
        Q[i] = pt.Q;
    }
    rhs += sh.ode.n_rhs - rhs_before;
    const double tau0 = tau.eval(0).v, H2_0 = H.eval(0).d2;
    sol.p0 = -2 * E_lens * tau0 * (Sigma - 1) * H2_0 / (1 - sigma_lens);
    sol.p[0] = sol.p0;
    sol.R_edge = sol.R.back();
    const double eta_e = sol.R_edge - R_ref;
    const Jet He = H.eval(sol.R_edge);
    sol.p_edge = -(He.d1 / std::sqrt(1 + He.d1 * He.d1)) * E_lens * tau.eval(R_ref).v * eta_e /
                 (R_ref * (R_ref - sigma_lens * eta_e));
    sol.p_fd = pressure_fd(sol.R, Q);
    sol.rhs_evaluations = rhs;

    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(sol.p[i]) || !std::isfinite(sol.p_fd[i]) || !std::isfinite(sol.eta_z[i]))
            fail("integration", "non-finite output at s = " + format_number(grid[i]) + " for Sigma = " + format_number(Sigma));
    return sol;
}

}  // namespace eyelens
