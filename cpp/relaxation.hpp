// Step 4 of the lens-eye coupling (coupling.hpp): the step from the accepted iterate u to the
// next, given the eye's answer u~ = G(u) of the fixed point u = G(u), and the safeguards of the
// relaxed methods. Displacements are nodal (N, 2) arrays (u_r, u_z) in cm.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>

#include "anderson.hpp"

namespace eyelens {

enum class RelaxationMethod {
    None,      // the paper's plain fixed point, u <- u~, with no safeguards
    Fixed,     // u <- u + omega (u~ - u)
    Aitken,    // the same with Aitken's dynamic omega: starts at omega, stays in [1e-3, 2]
    Anderson,  // Anderson acceleration of u -> u~ (anderson.hpp), mixing beta = min(omega, 1)
};

// The names "none", "fixed", "aitken", "anderson" (the scenes' spelling).
const char* relaxation_name(RelaxationMethod m);
// The method of a name, or nullopt if it names none.
std::optional<RelaxationMethod> relaxation_from_name(const std::string& name);
// The names, comma-separated, for messages.
std::string relaxation_names();

// max over nodes of |(u_r, u_z)|: the norm of every displacement change of the coupling [cm].
double max_node_norm(const Eigen::MatrixX2d& u);

// The relaxation of one coupled solve (one per solve; not for concurrent use). The methods
// other than None are safeguarded: a step whose surface map folds, or on whose surface the
// lens has no solution, is halved up to max_step_halvings times (the caller finds the failure,
// halve() shortens the step), and no step is longer than the trust region.
class Relaxation {
public:
    // omega in (0, 2] (else std::invalid_argument): the fixed factor, Aitken's first one, or
    // Anderson's mixing factor, capped at 1 (anderson_depth >= 1 differences; the mixer exists
    // for Anderson only, so the other methods take any omega of the range).
    Relaxation(RelaxationMethod method, double omega, int anderson_depth, int max_step_halvings,
               double trust_fraction);

    RelaxationMethod method() const { return method_; }
    bool safeguarded() const { return method_ != RelaxationMethod::None; }

    // The trust region of the safeguarded methods: no step longer (max over nodes) than
    // trust_fraction x eta_max, eta_max = max|eta| of the first, rigid-eye lens solve [cm]. The
    // lens-eye mismatch bounds what the eye can be asked to do (an infinitely stiff lens imposes
    // its shape: u ~ eta). Soft lenses never reach it (u << eta); stiff ones answer the first,
    // rigid-eye pressure with a displacement ~ E_lens tau that overshoots the solution many
    // times. Unbounded until set; no effect for None.
    void set_trust_region(double eta_max);

    // The step from the accepted iterate u to the next, from u~ = G(u) and res = u~ - u; starts
    // a new step (no halvings yet). The step is capped at the trust radius.
    Eigen::MatrixX2d next_step(const Eigen::MatrixX2d& u, const Eigen::MatrixX2d& u_tilde,
                               const Eigen::MatrixX2d& res);

    // Whether the current step may be halved (again): safeguarded, and fewer than
    // max_step_halvings halvings of it so far.
    bool may_halve() const { return safeguarded() && rejected_ < max_step_halvings_; }
    // Halves step, and the factor Aitken carries to the next step.
    void halve(Eigen::MatrixX2d& step);
    int step_halvings() const { return rejected_; }  // of the current step
    int halvings() const { return halvings_; }       // of the whole solve

private:
    RelaxationMethod method_;
    double omega_max_;
    double omega_;     // the factor now (Aitken: dynamic; Anderson: its beta)
    int max_step_halvings_;
    double trust_fraction_;
    std::optional<AndersonMixer> anderson_;
    Eigen::MatrixX2d res_prev_;  // Aitken's last residual
    double trust_;     // the largest step [cm]
    int rejected_ = 0;   // halvings of the current step
    int halvings_ = 0;   // all halvings so far
};

}  // namespace eyelens
