// Single micropatches traced by the photon tracer: the caustic has the kernel's
// mean (within 1 % of its sigma) and covariance (within 3 %, Frobenius,
// relative), for the cases the issue names.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "caustic/core/lens/micropatch.h"
#include "caustic/core/simulation/photon_tracer.h"

namespace caustic {
namespace {

struct Case {
    const char* name;
    Eigen::Vector2d mean_mm;  // relative to the patch centre, on the wall
    Eigen::Matrix2d cov_mm2;
    bool reflective = false;
    bool point_light = false;
    Eigen::Vector3d light_mm = Eigen::Vector3d::Zero();
};

Eigen::Matrix2d rotated(double sx, double sy, double degrees) {
    const Eigen::Matrix2d r = Eigen::Rotation2Dd(degrees * std::numbers::pi / 180.0).toRotationMatrix();
    return r * Eigen::Vector2d(sx * sx, sy * sy).asDiagonal() * r.transpose();
}

struct Traced {
    Eigen::Vector2d mean_error_sigmas;  // |traced - design| / sigma_min, per axis
    double cov_error = 0.0;             // relative Frobenius
    double residual = 0.0;
};

Traced designAndTrace(const Case& c, const Eigen::Vector2d& centre = Eigen::Vector2d::Zero(), int corrections = 1) {
    Gaussian kernel;
    kernel.weight = 1.0;
    kernel.mean_mm = centre + c.mean_mm;
    kernel.cov_mm2 = c.cov_mm2;
    MicropatchOptions o;
    o.moment_corrections = corrections;
    o.reflective = c.reflective;
    o.light.point = c.point_light;
    o.light.position_mm = c.light_mm;
    const Micropatch patch = designMicropatch(kernel, centre, o);
    TraceOptions t;
    t.photons = 400'000;
    t.point_light = c.point_light;
    t.light_mm = c.light_mm;
    t.wall.pixel_mm = 0.5;
    if (c.point_light) t.emission_margin_mm = 0.5;  // light through the flat face around the lone patch
    const TraceResult r = tracePhotons(patch.surface, t);
    EXPECT_EQ(r.accounting.total_internal_reflection, 0) << c.name;
    if (!c.point_light) {
        EXPECT_EQ(r.accounting.lost, 0) << c.name;  // a point light's margin photons miss the patch
    }
    const double sigma = std::sqrt(eigenSymmetric2(c.cov_mm2).lambda_min);
    Traced out;
    out.mean_error_sigmas = (r.mean_mm - kernel.mean_mm).cwiseAbs() / sigma;
    out.cov_error = (r.cov_mm2 - c.cov_mm2).norm() / c.cov_mm2.norm();
    out.residual = patch.residual_rms;
    return out;
}

class TracedPatch : public ::testing::TestWithParam<Case> {};

TEST_P(TracedPatch, ThrowsItsKernel) {
    const Case& c = GetParam();
    const Traced t = designAndTrace(c);
    EXPECT_LT(t.mean_error_sigmas.maxCoeff(), 0.01) << c.name << ": " << t.mean_error_sigmas.transpose();
    EXPECT_LT(t.cov_error, 0.03) << c.name;
    RecordProperty("cov_error", std::to_string(t.cov_error));
    RecordProperty("mean_error_sigmas", std::to_string(t.mean_error_sigmas.maxCoeff()));
}

Eigen::Matrix2d prototypeCov() {
    Eigen::Matrix2d m;
    m << 1.44, 0.3, 0.3, 0.36;
    return m;
}

INSTANTIATE_TEST_SUITE_P(Kernels, TracedPatch,
                         ::testing::Values(
                             // docs/optics.md §4's prototype.
                             Case{"prototype", Eigen::Vector2d(5.0, -3.0), prototypeCov()},
                             Case{"isotropic", Eigen::Vector2d(2.0, 1.0), Eigen::Matrix2d::Identity()},
                             Case{"anisotropic 4:1 at 30 degrees", Eigen::Vector2d(-3.0, 4.0), rotated(2.0, 0.5, 30.0)},
                             Case{"40 mm off-axis", Eigen::Vector2d(40.0, 0.0), rotated(1.2, 0.8, -20.0)},
                             Case{"reflective", Eigen::Vector2d(3.0, -2.0), rotated(1.0, 0.7, 45.0), true},
                             Case{"point light at 2 m", Eigen::Vector2d(5.0, -3.0), prototypeCov(), false, true,
                                  Eigen::Vector3d(150.0, -80.0, 2000.0)},
                             Case{"reflective, point light at 2 m", Eigen::Vector2d(-4.0, 2.0), rotated(1.1, 0.6, 10.0),
                                  true, true, Eigen::Vector3d(-60.0, 40.0, 2000.0)}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                             std::string name = info.param.name;
                             for (char& ch : name)
                                 if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                             return name;
                         });

TEST(TracedPatch, TheOpenLoopDesignFallsShortAndTheCorrectionMends) {
    // The paper's open-loop patch for a 4:1 kernel at 30 degrees throws a
    // caustic more than 3 % off in covariance (the least-squares surface cannot
    // follow the mapping); one moment correction brings it under 1 %.
    const Case c{"4:1 at 30", Eigen::Vector2d(-3.0, 4.0), rotated(2.0, 0.5, 30.0)};
    EXPECT_GT(designAndTrace(c, Eigen::Vector2d::Zero(), 0).cov_error, 0.03);
    EXPECT_LT(designAndTrace(c, Eigen::Vector2d::Zero(), 1).cov_error, 0.01);
}

TEST(TracedPatch, APatchAwayFromTheOriginThrowsTheSame) {
    // Designed at (30, -20) mm on the lens for a kernel at the same offset: the
    // same caustic, moved (the design uses absolute positions throughout).
    const Case c{"moved", Eigen::Vector2d(5.0, -3.0), prototypeCov()};
    const Traced at_origin = designAndTrace(c), moved = designAndTrace(c, Eigen::Vector2d(30.0, -20.0));
    EXPECT_LT(moved.mean_error_sigmas.maxCoeff(), 0.01);
    EXPECT_NEAR(moved.cov_error, at_origin.cov_error, 0.005);
}

}  // namespace
}  // namespace caustic
