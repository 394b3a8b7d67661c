#include "relaxation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace eyelens {
namespace {

constexpr RelaxationMethod kMethods[] = {RelaxationMethod::None, RelaxationMethod::Fixed, RelaxationMethod::Aitken,
                                         RelaxationMethod::Anderson};

}  // namespace

const char* relaxation_name(RelaxationMethod m) {
    switch (m) {
    case RelaxationMethod::None: return "none";
    case RelaxationMethod::Fixed: return "fixed";
    case RelaxationMethod::Aitken: return "aitken";
    case RelaxationMethod::Anderson: return "anderson";
    }
    throw std::invalid_argument("RelaxationMethod: not a method");
}

std::optional<RelaxationMethod> relaxation_from_name(const std::string& name) {
    for (RelaxationMethod m : kMethods)
        if (name == relaxation_name(m)) return m;
    return std::nullopt;
}

std::string relaxation_names() {
    std::string s;
    for (RelaxationMethod m : kMethods) s += (s.empty() ? "" : ", ") + std::string(relaxation_name(m));
    return s;
}

double max_node_norm(const Eigen::MatrixX2d& u) {
    return u.rows() ? u.rowwise().norm().maxCoeff() : 0.0;
}

Relaxation::Relaxation(RelaxationMethod method, double omega, int anderson_depth, int max_step_halvings,
                       double trust_fraction)
    : method_(method), max_step_halvings_(max_step_halvings), trust_fraction_(trust_fraction), trust_(INFINITY) {
    relaxation_name(method);  // throws for a value outside the enumeration
    if (!(omega > 0 && omega <= 2)) throw std::invalid_argument("CouplingOptions.omega: must lie in (0, 2]");
    omega_max_ = method == RelaxationMethod::Anderson ? std::min(omega, 1.0) : omega;
    omega_ = omega_max_;
    if (method == RelaxationMethod::Anderson) anderson_.emplace(anderson_depth, omega_);
}

Eigen::MatrixX2d Relaxation::next_step(const Eigen::MatrixX2d& u, const Eigen::MatrixX2d& u_tilde,
                                       const Eigen::MatrixX2d& res) {
    rejected_ = 0;
    Eigen::MatrixX2d step;
    switch (method_) {
    case RelaxationMethod::None:
        step = res;
        break;
    case RelaxationMethod::Fixed:
        omega_ = std::min(2 * omega_, omega_max_);  // recover from halvings
        step = omega_ * res;
        break;
    case RelaxationMethod::Aitken:
        if (res_prev_.size()) {
            const Eigen::MatrixX2d dr = res - res_prev_;
            const double dd = dr.squaredNorm();
            if (dd > 0) omega_ = std::clamp(-omega_ * (res_prev_.cwiseProduct(dr)).sum() / dd, 1e-3, 2.0);
        }
        step = omega_ * res;
        break;
    case RelaxationMethod::Anderson: {
        omega_ = std::min(2 * omega_, omega_max_);
        anderson_->set_beta(omega_);
        const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(u.data(), u.size());
        const Eigen::VectorXd gx = Eigen::Map<const Eigen::VectorXd>(u_tilde.data(), u_tilde.size());
        const Eigen::VectorXd next = anderson_->update(x, gx);
        step = Eigen::Map<const Eigen::MatrixX2d>(next.data(), u.rows(), 2) - u;
        break;
    }
    }
    res_prev_ = res;
    const double step_norm = max_node_norm(step);
    if (step_norm > trust_) {
        step *= trust_ / step_norm;
        if (method_ != RelaxationMethod::Anderson) omega_ *= trust_ / step_norm;  // Aitken needs the factor used
    }
    return step;
}

void Relaxation::set_trust_region(double eta_max) {
    if (safeguarded()) trust_ = trust_fraction_ * eta_max;
}

void Relaxation::halve(Eigen::MatrixX2d& step) {
    step *= 0.5;
    omega_ *= 0.5;
    ++rejected_;
    ++halvings_;
}

}  // namespace eyelens
