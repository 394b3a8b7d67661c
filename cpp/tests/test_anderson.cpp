// Anderson acceleration on linear fixed points x = A x + b, where the exact answer is known:
// for a linear map, Anderson with a history as long as the dimension is a Krylov method and
// reaches the fixed point in at most dim + 1 steps in exact arithmetic, whatever the spectrum.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <stdexcept>

#include "anderson.hpp"

using namespace eyelens;

namespace {

// A symmetric iteration matrix with eigenvalues spread over [-5, 0.5]: the plain iteration
// diverges (spectral radius 5), as the lens-eye map does for stiff lenses (its gain is negative
// and large for short surface waves).
Eigen::MatrixXd iteration_matrix(int n) {
    Eigen::VectorXd lam = Eigen::VectorXd::LinSpaced(n, -5.0, 0.5);
    const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Eigen::MatrixXd::Random(n, n)).householderQ();
    return Q * lam.asDiagonal() * Q.transpose();
}

}  // namespace

TEST(Anderson, FirstStepIsTheRelaxedStep) {
    AndersonMixer mix(5, 0.5);
    const Eigen::VectorXd x = Eigen::VectorXd::Constant(3, 1.0), g = Eigen::VectorXd::Constant(3, 3.0);
    EXPECT_TRUE(mix.update(x, g).isApprox(Eigen::VectorXd::Constant(3, 2.0)));
    EXPECT_EQ(mix.size(), 0);
}

TEST(Anderson, SolvesADivergentLinearFixedPointInDimPlusOneSteps) {
    const int n = 8;
    const Eigen::MatrixXd A = iteration_matrix(n);
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, 1.0, 2.0);
    const Eigen::VectorXd x_star = (Eigen::MatrixXd::Identity(n, n) - A).lu().solve(b);
    AndersonMixer mix(n, 1.0);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    int k = 0;
    // 1e-9 of |x*|: round-off of the least squares grows with the spread of the residuals
    // (condition ~ 1e3 here), far below this.
    while ((x - x_star).norm() > 1e-9 * x_star.norm() && k < 3 * n) {
        x = mix.update(x, A * x + b);
        ++k;
    }
    EXPECT_LE(k, n + 2);
    EXPECT_LE(mix.size(), n);
    // The plain iteration from the same start moves away.
    Eigen::VectorXd y = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n + 2; ++i) y = A * y + b;
    EXPECT_GT((y - x_star).norm(), 10 * x_star.norm());
}

TEST(Anderson, ShortHistoryStillConvergesAndStaysBounded) {
    const int n = 30;
    const Eigen::MatrixXd A = iteration_matrix(n);
    const Eigen::VectorXd b = Eigen::VectorXd::Ones(n);
    const Eigen::VectorXd x_star = (Eigen::MatrixXd::Identity(n, n) - A).lu().solve(b);
    AndersonMixer mix(10, 1.0);  // depth below the dimension: restarted-Krylov-like, slower
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < 300 && (x - x_star).norm() > 1e-8 * x_star.norm(); ++k) {
        x = mix.update(x, A * x + b);
        ASSERT_TRUE(x.allFinite());
    }
    EXPECT_LE(mix.size(), 10);
    EXPECT_LT((x - x_star).norm(), 1e-8 * x_star.norm());
}

TEST(Anderson, RepeatedPairsDoNotBreakTheLeastSquares) {
    // The same point evaluated again adds a zero difference; the rank threshold drops it.
    AndersonMixer mix(4, 1.0);
    const Eigen::VectorXd x = Eigen::VectorXd::Constant(4, 1.0), g = Eigen::VectorXd::Constant(4, 2.0);
    for (int k = 0; k < 6; ++k) {
        const Eigen::VectorXd next = mix.update(x, g);
        ASSERT_TRUE(next.allFinite());
        EXPECT_TRUE(next.isApprox(g));
    }
    EXPECT_LT(mix.last_gamma_norm(), 1e-12);
}

TEST(Anderson, ResetForgetsAndBadInputThrows) {
    AndersonMixer mix(3, 1.0);
    mix.update(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Ones(2));
    mix.update(Eigen::VectorXd::Ones(2), Eigen::VectorXd::Constant(2, 1.5));
    EXPECT_EQ(mix.size(), 1);
    mix.reset();
    EXPECT_EQ(mix.size(), 0);
    EXPECT_THROW(mix.update(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3)), std::invalid_argument);
    EXPECT_THROW(AndersonMixer(0, 1.0), std::invalid_argument);
    EXPECT_THROW(AndersonMixer(3, 0.0), std::invalid_argument);
    EXPECT_THROW(AndersonMixer(3, 1.5), std::invalid_argument);
    EXPECT_THROW(mix.set_beta(-1), std::invalid_argument);
}
