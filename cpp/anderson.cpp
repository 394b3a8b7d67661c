#include "anderson.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <stdexcept>

namespace eyelens {

AndersonMixer::AndersonMixer(int depth, double beta) : depth_(depth) {
    if (depth < 1) throw std::invalid_argument("AndersonMixer: depth must be >= 1");
    set_beta(beta);
}

void AndersonMixer::set_beta(double beta) {
    if (!(beta > 0 && beta <= 1)) throw std::invalid_argument("AndersonMixer: beta must lie in (0, 1]");
    beta_ = beta;
}

void AndersonMixer::reset() {
    have_prev_ = false;
    count_ = next_ = 0;
    gamma_norm_ = 0;
}

Eigen::VectorXd AndersonMixer::update(const Eigen::VectorXd& x, const Eigen::VectorXd& g) {
    if (x.size() != g.size()) throw std::invalid_argument("AndersonMixer::update: x and g differ in size");
    if (have_prev_ && x.size() != x_prev_.size()) throw std::invalid_argument("AndersonMixer::update: size changed");
    const Eigen::VectorXd f = g - x;
    if (have_prev_) {
        if (dF_.rows() != x.size()) {
            dX_.resize(x.size(), depth_);
            dF_.resize(x.size(), depth_);
        }
        dX_.col(next_) = x - x_prev_;
        dF_.col(next_) = f - f_prev_;
        next_ = (next_ + 1) % depth_;
        count_ = std::min(count_ + 1, depth_);
    }
    x_prev_ = x;
    f_prev_ = f;
    have_prev_ = true;
    gamma_norm_ = 0;
    if (count_ == 0) return x + beta_ * f;

    const auto F = dF_.leftCols(count_);
    // All differences zero (the same point evaluated again): nothing to learn from them.
    if (!(F.cwiseAbs().maxCoeff() > 0)) return x + beta_ * f;
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(F);
    // Differences that are (nearly) linear combinations of others carry no new secant
    // information and would make gamma huge; the threshold drops them (basic solution).
    qr.setThreshold(1e-10);
    const Eigen::VectorXd gamma = qr.solve(f);
    if (!gamma.allFinite()) {  // defensive: never hand a non-finite step to the caller
        reset();
        return x + beta_ * f;
    }
    gamma_norm_ = gamma.lpNorm<1>();
    return x - dX_.leftCols(count_) * gamma + beta_ * (f - F * gamma);
}

}  // namespace eyelens
