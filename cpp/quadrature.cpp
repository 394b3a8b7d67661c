// Triangle rules: the degree-5 rule is Radon's closed form; the others are the symmetric
// Dunavant rules, their orbit parameters re-solved from the moment equations to full
// double precision (test_elasticity checks exactness up to each degree).
#include "quadrature.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace eyelens {
namespace {

// Orbits of barycentric points: the centroid, (a, a, 1-2a) and its 3 permutations, and
// (a, b, 1-a-b) and its 6 permutations. Weights are given for a unit-area triangle.
struct RuleBuilder {
    TriangleRule rule;
    explicit RuleBuilder(int degree) { rule.degree = degree; }
    void add(double xi, double eta, double w) {
        rule.xi.push_back({xi, eta});
        rule.w.push_back(0.5 * w);
    }
    RuleBuilder& centroid(double w) { add(1.0 / 3, 1.0 / 3, w); return *this; }
    RuleBuilder& orbit3(double w, double a) {
        const double b = 1 - 2 * a;
        add(a, a, w); add(a, b, w); add(b, a, w);
        return *this;
    }
    RuleBuilder& orbit6(double w, double a, double b) {
        const double c = 1 - a - b;
        add(a, b, w); add(b, a, w); add(a, c, w); add(c, a, w); add(b, c, w); add(c, b, w);
        return *this;
    }
};

TriangleRule make_rule(int degree) {
    RuleBuilder r(degree);
    switch (degree) {
    case 4:
        r.orbit3(0.22338158967801094, 0.44594849091596467).orbit3(0.10995174365532243, 0.0915762135097711);
        break;
    case 5: {
        const double s = std::sqrt(15.0);
        r.centroid(9.0 / 40).orbit3((155 - s) / 1200, (6 - s) / 21).orbit3((155 + s) / 1200, (6 + s) / 21);
        break;
    }
    case 6:
        r.orbit3(0.11678627572641076, 0.24928674517089094)
            .orbit3(0.0508449063702123, 0.06308901449150593)
            .orbit6(0.08285107561835511, 0.053145049844804164, 0.3103524510337991);
        break;
    case 8:
        r.centroid(0.14431560767778476)
            .orbit3(0.09509163426728338, 0.4592925882927248)
            .orbit3(0.10321737053472953, 0.17056930775176105)
            .orbit3(0.03245849762319974, 0.05054722831703256)
            .orbit6(0.027230314174429546, 0.008394777409946395, 0.2631128296346448);
        break;
    default:
        throw std::invalid_argument("quadrature_degree = " + std::to_string(degree) +
                                    ": supported triangle rule degrees are 4, 5, 6, 8");
    }
    return r.rule;
}

}  // namespace

const TriangleRule& triangle_rule(int degree) {
    static const TriangleRule r4 = make_rule(4), r5 = make_rule(5), r6 = make_rule(6), r8 = make_rule(8);
    switch (degree) {
    case 4: return r4;
    case 5: return r5;
    case 6: return r6;
    case 8: return r8;
    default: make_rule(degree);  // throws for an unsupported degree
    }
    throw std::logic_error("unreachable");
}

LineRule gauss_legendre(int n) {
    if (n < 1 || n > 64) throw std::invalid_argument("gauss_legendre: n = " + std::to_string(n) + " not in [1, 64]");
    LineRule g;
    g.t.resize(n);
    g.w.resize(n);
    // Newton on P_n from the Chebyshev-like initial guesses; converges in a few steps.
    for (int i = 0; i < n; ++i) {
        double x = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 0;
        for (int it = 0; it < 100; ++it) {
            double p0 = 1, p1 = x;
            for (int k = 2; k <= n; ++k) {
                const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (x * p1 - p0) / (x * x - 1);
            const double dx = p1 / dp;
            x -= dx;
            if (std::fabs(dx) < 1e-16) break;
        }
        g.t[n - 1 - i] = 0.5 * (1 + x);
        g.w[n - 1 - i] = 1.0 / ((1 - x * x) * dp * dp);  // = (2/((1-x^2)P_n'^2)) / 2 on [0,1]
    }
    return g;
}

}  // namespace eyelens
