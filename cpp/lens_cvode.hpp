// Internal to the lens solver: one integration ("shot") of the lens IVP with CVODE, set up once
// per solve and re-initialised for every shot. Root functions stop a shot where the lens folds
// (R_lens' = 0) or leaves the usable surface (R_lens reaches LensOde::R_steep); a right-hand
// side refused by a guard is classified the same way. Lengths in cm.
#pragma once
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>

#include <string>
#include <vector>

#include "lens.hpp"
#include "lens_ode.hpp"

namespace eyelens::detail {

class Cvode {
public:
    // Keeps a reference to ode, which must outlive this. Throws SolverFailure("integration")
    // if CVODE cannot be set up.
    Cvode(LensOde& ode, const LensOptions& opt);
    ~Cvode();
    Cvode(const Cvode&) = delete;
    Cvode& operator=(const Cvode&) = delete;

    // Integrate from (r0, T0, R0) to r_end, one internal step at a time, and read the state at
    // each of `outs` (ascending, in (r0, r_end]) off CVODE's interpolant. Asking CVODE for
    // r_end on every call keeps its initial-step heuristic (which looks at tout) and hence the
    // whole step sequence independent of the output points. Fills shot.end, r_end, F, T, R,
    // steps and rhs_evaluations; throws SolverFailure ("integration", or "surface_domain" when
    // the shot leaves the lens posterior).
    void integrate(double Sigma, double r0, double T0, double R0, double r_end,
                   const std::vector<double>& outs, LensShot& shot);

private:
    void classify_failure(int flag, double Sigma, double t, LensShot& shot);
    void check(int flag, const char* what);
    void release();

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

}  // namespace eyelens::detail
