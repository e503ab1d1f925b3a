#include "caustic/core/decomposition/gaussian_mixture.h"

#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <sstream>

#include "caustic/core/util/error.h"

namespace caustic {

double gaussianDensity(const Gaussian& g, const Eigen::Vector2d& x) {
    const Eigen::Vector2d d = x - g.mean_mm;
    const double det = g.cov_mm2.determinant();
    const double q = d.dot(g.cov_mm2.inverse() * d);
    return std::exp(-0.5 * q) / (2.0 * std::numbers::pi * std::sqrt(det));
}

double mixtureDensity(const GaussianMixture& mixture, const Eigen::Vector2d& x) {
    double f = 0.0;
    for (const Gaussian& g : mixture.gaussians) f += g.weight * gaussianDensity(g, x);
    return f;
}

SymmetricEigen2 eigenSymmetric2(const Eigen::Matrix2d& m) {
    const double a = m(0, 0), b = 0.5 * (m(0, 1) + m(1, 0)), c = m(1, 1);
    const double mean = 0.5 * (a + c);
    const double radius = std::hypot(0.5 * (a - c), b);
    SymmetricEigen2 e;
    e.lambda_max = mean + radius;
    e.lambda_min = mean - radius;
    // Direction of the major axis: angle 0.5 * atan2(2b, a - c) (any for a circle).
    const double theta = 0.5 * std::atan2(2.0 * b, a - c);
    e.major = Eigen::Vector2d(std::cos(theta), std::sin(theta));
    return e;
}

void checkCovariance(const Eigen::Matrix2d& cov, const std::string& what) {
    std::ostringstream msg;
    msg << what << ": covariance [[" << cov(0, 0) << ", " << cov(0, 1) << "], [" << cov(1, 0) << ", " << cov(1, 1)
        << "]] mm^2 ";
    if (!cov.allFinite()) throw InputError(msg.str() + "is not finite");
    const double scale = std::abs(cov(0, 0)) + std::abs(cov(1, 1));
    if (std::abs(cov(0, 1) - cov(1, 0)) > 1e-9 * scale) throw InputError(msg.str() + "is not symmetric");
    if (!(cov(0, 0) > 0.0) || !(cov.determinant() > 0.0)) throw InputError(msg.str() + "is not positive definite");
}

}  // namespace caustic
