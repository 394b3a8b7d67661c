// CVODE for the lens IVP (lens_cvode.hpp).
#include "lens_cvode.hpp"

#include <cvode/cvode.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <cstdlib>
#include <string>

#include "errors.hpp"
#include "format.hpp"

namespace eyelens::detail {
namespace {

// CVodeGetReturnFlagName allocates its answer.
std::string flag_name(int flag) {
    char* c = CVodeGetReturnFlagName(flag);
    std::string out = c ? c : "unknown flag";
    free(c);
    return out;
}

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

}  // namespace

Cvode::Cvode(LensOde& ode, const LensOptions& opt) : ode_(ode), max_steps_(opt.max_steps) {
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

Cvode::~Cvode() { release(); }

void Cvode::integrate(double Sigma, double r0, double T0, double R0, double r_end,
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

// A failed RHS can only come from a guard, so it means the lens left where g and H exist.
void Cvode::classify_failure(int flag, double Sigma, double t, LensShot& shot) {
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

void Cvode::check(int flag, const char* what) {
    if (flag != CV_SUCCESS) {
        const std::string msg = std::string(what) + " failed: " + flag_name(flag) + " " + last_error_;
        release();
        fail("integration", msg);
    }
}

void Cvode::release() {
    if (mem_) CVodeFree(&mem_);
    if (nls_) SUNNonlinSolFree(nls_);
    if (ls_) SUNLinSolFree(ls_);
    if (A_) SUNMatDestroy(A_);
    if (y_) N_VDestroy(y_);
    if (dky_) N_VDestroy(dky_);
    if (ctx_) SUNContext_Free(&ctx_);
    mem_ = nullptr; nls_ = nullptr; ls_ = nullptr; A_ = nullptr; y_ = nullptr; dky_ = nullptr; ctx_ = nullptr;
}

}  // namespace eyelens::detail
