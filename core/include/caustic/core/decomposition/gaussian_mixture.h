#pragma once
// A 2-D Gaussian mixture on the wall: the decomposition of a target.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace caustic {

struct Gaussian {
    double weight = 0.0;                                    // share of the total light
    Eigen::Vector2d mean_mm = Eigen::Vector2d::Zero();      // optics frame, on the wall
    Eigen::Matrix2d cov_mm2 = Eigen::Matrix2d::Identity();  // symmetric positive definite
};

struct GaussianMixture {
    double width_mm = 0.0;  // the target rectangle [0, W] x [0, H] on the wall
    double height_mm = 0.0;
    std::vector<Gaussian> gaussians;
    bool mirrored_for_mirror = false;  // made from the picture mirrored in x, for a mirror (target.h wallFromViewer)
};

// N(x; mean, cov), in mm^-2.
double gaussianDensity(const Gaussian& g, const Eigen::Vector2d& x_mm);

// Sum of weight * N over all kernels, in mm^-2 (every kernel; for tests and checks).
double mixtureDensity(const GaussianMixture& mixture, const Eigen::Vector2d& x_mm);

// Symmetric eigen-decomposition of a 2x2 symmetric matrix: eigenvalues in
// ascending order and the unit eigenvector of the larger one.
struct SymmetricEigen2 {
    double lambda_min = 0.0;
    double lambda_max = 0.0;
    Eigen::Vector2d major = Eigen::Vector2d::UnitX();
};
SymmetricEigen2 eigenSymmetric2(const Eigen::Matrix2d& m);

// Throws InputError naming `what` unless cov is finite, symmetric (to rounding)
// and positive definite.
void checkCovariance(const Eigen::Matrix2d& cov, const std::string& what);

}  // namespace caustic
