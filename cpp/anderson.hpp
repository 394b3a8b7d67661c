// Anderson acceleration of a fixed point x = G(x) (type II, Walker & Ni, SIAM J. Numer. Anal. 49
// (2011)), used by the lens-eye coupling for stiff lenses. From the last m differences of the
// residuals f = G(x) - x it takes the combination that minimises the linearised residual, so it
// damps every mode of the iteration map at once, where one relaxation factor (Aitken) must be
// small enough for the fastest mode and is then slow for the others.
#pragma once
#include <Eigen/Core>

namespace eyelens {

class AndersonMixer {
public:
    // depth m >= 1: residual differences kept; beta in (0, 1]: mixing of the residual.
    AndersonMixer(int depth, double beta);

    // Next iterate from x_k and g_k = G(x_k):
    //   x_{k+1} = x_k - dX gamma + beta (f_k - dF gamma),  gamma = argmin |f_k - dF gamma|_2,
    // dX, dF the last m differences of iterates and residuals. The first call (or the first after
    // reset) is the relaxed step x_k + beta f_k. Columns that make dF numerically rank-deficient
    // (|R_jj| < 1e-10 |R_00| in a column-pivoted QR) are dropped from the least-squares problem.
    Eigen::VectorXd update(const Eigen::VectorXd& x, const Eigen::VectorXd& g);

    void set_beta(double beta);
    // Forget the history (after a safeguard shortened a step: the secant pairs no longer
    // describe the map near the new iterate).
    void reset();
    // Differences held now (0 after reset; at most depth).
    int size() const { return count_; }
    // |gamma|_1 of the last update (0 when no history): large values flag an ill-posed step.
    double last_gamma_norm() const { return gamma_norm_; }

private:
    int depth_;
    double beta_;
    bool have_prev_ = false;
    Eigen::VectorXd x_prev_, f_prev_;
    // The differences as columns, overwritten round-robin once depth are held (the least-squares
    // problem does not care about their order).
    Eigen::MatrixXd dX_, dF_;
    int count_ = 0, next_ = 0;
    double gamma_norm_ = 0;
};

}  // namespace eyelens
