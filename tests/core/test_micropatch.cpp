// The micropatch's pieces against closed forms: the concentric map, the
// truncated Box-Muller warp, the facet normal, the flat-face entry point, the
// gradient integration; and the patch's bad input.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <numbers>

#include "caustic/core/lens/gradient_integration.h"
#include "caustic/core/lens/micropatch.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

TEST(Micropatch, ConcentricMapIsAnAreaPreservingBijectionOntoTheDisc) {
    EXPECT_NEAR(concentricDisk(0.5, 0.5).norm(), 0.0, 1e-15);
    EXPECT_NEAR(concentricDisk(1.0, 0.5).norm(), 1.0, 1e-15);
    EXPECT_NEAR(concentricDisk(0.0, 0.0).norm(), 1.0, 1e-15);
    // Jacobian determinant = pi / 4 everywhere (the square's area 4 on [-1,1]^2 onto the disc's pi).
    const double h = 1e-6;
    Rng rng(1);
    for (int k = 0; k < 200; ++k) {
        const double s = 0.01 + 0.98 * rng.uniform(), t = 0.01 + 0.98 * rng.uniform();
        if (std::abs(std::abs(2 * s - 1) - std::abs(2 * t - 1)) < 1e-3) continue;  // the map's seams
        const Eigen::Vector2d ds = (concentricDisk(s + h, t) - concentricDisk(s - h, t)) / (2 * h);
        const Eigen::Vector2d dt = (concentricDisk(s, t + h) - concentricDisk(s, t - h)) / (2 * h);
        EXPECT_NEAR(ds.x() * dt.y() - ds.y() * dt.x(), std::numbers::pi, 1e-5) << s << " " << t;
        EXPECT_LE(concentricDisk(s, t).norm(), 1.0);
    }
}

TEST(Micropatch, TruncationFactorMatchesTheClosedForm) {
    EXPECT_NEAR(truncatedCovarianceFactor(3.0), 0.949, 5e-4);  // docs/optics.md §4.2
    EXPECT_NEAR(truncatedCovarianceFactor(10.0), 1.0, 1e-15);
    // Against the integral: E[r^2 ; r < k] / 2 / P(r < k) for r^2 ~ Exp(1/2).
    const double k = 2.0, e = std::exp(-0.5 * k * k);
    const double second = 2.0 - (k * k + 2.0) * e;  // int_0^{k^2} s e^{-s/2} / 2 ds
    EXPECT_NEAR(truncatedCovarianceFactor(k), second / 2.0 / (1.0 - e), 1e-14);
}

TEST(Micropatch, WallPointsHaveTheKernelsMeanAndCovariance) {
    // Uniform (s, t) mapped through the warp: the truncated Gaussian designed
    // for Sigma / c(k) has mean mu and covariance Sigma.
    const Eigen::Vector2d mu(5.0, -3.0);
    Eigen::Matrix2d cov;
    cov << 1.44, 0.3, 0.3, 0.36;
    const double k = 3.0;
    const Eigen::Matrix2d root = sqrtSymmetric(cov / truncatedCovarianceFactor(k));
    EXPECT_LT((root * root - cov / truncatedCovarianceFactor(k)).norm(), 1e-12);
    const int n = 600;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
    double max_radius = 0.0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d p = wallPoint((i + 0.5) / n, (j + 0.5) / n, mu, root, k);
            m += p;
            c += p * p.transpose();
            const Eigen::Vector2d q = root.inverse() * (mu - p);
            max_radius = std::max(max_radius, q.norm());
        }
    m /= n * n;
    c = c / (n * n) - m * m.transpose();
    EXPECT_LT((m - mu).norm(), 1e-6);
    EXPECT_LT((c - cov).norm() / cov.norm(), 2e-3);  // midpoint sampling of the steep rim
    // Never past k sigma; the outermost midpoints (1/1200 from the rim) reach 2.91.
    EXPECT_LT(max_radius, k);
    EXPECT_GT(max_radius, 2.9);
}

TEST(Micropatch, FacetGradientObeysSnellAndTheMirrorLaw) {
    Eigen::Vector2d g;
    const Eigen::Vector3d down(0, 0, -1);
    ASSERT_TRUE(facetGradient(down, down, 1.49, false, g));
    EXPECT_NEAR(g.norm(), 0.0, 1e-15);  // a slab: no tilt
    // Deflect by 10 degrees in x: the face tilted by theta_i satisfies
    // 1.49 sin(theta_i) = sin(theta_i + 10 deg).
    const double dev = 10.0 * std::numbers::pi / 180.0;
    const Eigen::Vector3d out(std::sin(dev), 0, -std::cos(dev));
    ASSERT_TRUE(facetGradient(down, out, 1.49, false, g));
    const double tilt = std::atan(g.x());
    EXPECT_NEAR(1.49 * std::sin(tilt), std::sin(tilt + dev), 1e-12);
    EXPECT_EQ(g.y(), 0.0);
    // A mirror tilts by half the deviation.
    const Eigen::Vector3d up(std::sin(dev), 0, std::cos(dev));
    ASSERT_TRUE(facetGradient(down, up, 1.49, true, g));
    EXPECT_NEAR(std::atan(g.x()), dev / 2.0, 1e-12);
    // Beyond glass's largest deviation, 90 deg - critical angle = 47.8 deg: no surface.
    const double far = 50.0 * std::numbers::pi / 180.0;
    EXPECT_FALSE(facetGradient(down, Eigen::Vector3d(std::sin(far), 0, -std::cos(far)), 1.49, false, g));
}

TEST(Micropatch, FlatFaceEntrySatisfiesSnell) {
    const Eigen::Vector3d light(30.0, -20.0, 2000.0), g(1.0, 2.0, -4.0);
    const Eigen::Vector3d f = flatFaceEntry(light, g, 1.49);
    EXPECT_EQ(f.z(), 0.0);
    const Eigen::Vector3d in = (f - light).normalized(), inside = (g - f).normalized();
    EXPECT_NEAR(in.head<2>().norm(), 1.49 * inside.head<2>().norm(), 1e-12);                // sin(air) = ior sin(glass)
    EXPECT_NEAR(in.head<2>().normalized().dot(inside.head<2>().normalized()), 1.0, 1e-12);  // one plane
    const Eigen::Vector3d below = flatFaceEntry(Eigen::Vector3d(1.0, 2.0, 500.0), g, 1.49);
    EXPECT_NEAR((below - Eigen::Vector3d(1.0, 2.0, 0.0)).norm(), 0.0, 1e-12);
}

// Gradients of h(x, y) = a x^2 + b x y + c y^2 + d x: the trapezoid rule is
// exact for them, so the integration must return h itself (less its mean).
TEST(GradientIntegration, RecoversAQuadraticExactly) {
    const int nx = 37, ny = 23;
    const double pitch = 0.05, a = 0.3, b = -0.2, c = 0.7, d = 0.1;
    std::vector<double> gx(nx * ny), gy(nx * ny), truth(nx * ny), h;
    double mean = 0.0;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const double x = i * pitch, y = j * pitch;
            const int p = j * nx + i;
            gx[p] = 2 * a * x + b * y + d;
            gy[p] = b * x + 2 * c * y;
            mean += (truth[p] = a * x * x + b * x * y + c * y * y + d * x);
        }
    mean /= nx * ny;
    const GradientIntegrator integrator(nx, ny);
    EXPECT_LT(integrator.integrate(gx, gy, pitch, h), 1e-12);
    for (int p = 0; p < nx * ny; ++p) EXPECT_NEAR(h[p], truth[p] - mean, 1e-12);
}

TEST(GradientIntegration, DctAndSparseSolveTheSameLeastSquaresProblem) {
    // A field with curl: no exact integral; both must find the same minimiser.
    const int nx = 31, ny = 19;
    Rng rng(3);
    std::vector<double> gx(nx * ny), gy(nx * ny), a, b;
    for (int p = 0; p < nx * ny; ++p) {
        gx[p] = rng.uniform() - 0.5;
        gy[p] = rng.uniform() - 0.5;
    }
    const double ra = GradientIntegrator(nx, ny).integrate(gx, gy, 0.1, a);
    const double rb = integrateGradientsSparse(nx, ny, gx, gy, 0.1, b);
    EXPECT_NEAR(ra, rb, 1e-12);
    EXPECT_GT(ra, 0.1);  // random slopes are far from integrable
    for (int p = 0; p < nx * ny; ++p) EXPECT_NEAR(a[p], b[p], 1e-11);
}

Gaussian kernel(double x, double y, double a, double b, double c) {
    Gaussian g;
    g.weight = 1.0;
    g.mean_mm = Eigen::Vector2d(x, y);
    g.cov_mm2 << a, b, b, c;
    return g;
}

TEST(Micropatch, OpticsPrototypeHeightRange) {
    // docs/optics.md §4's prototype: mu = (5, -3) mm, Sigma = [[1.44, 0.3], [0.3, 0.36]],
    // a = 2.8 mm, 140 facets, D = 250 mm, ior 1.49: a height range of 0.18 mm.
    const Micropatch p = designMicropatch(kernel(5, -3, 1.44, 0.3, 0.36), Eigen::Vector2d::Zero(), {});
    EXPECT_NEAR(p.height_range_mm, 0.18, 0.01);
    EXPECT_LT(p.residual_rms, 2e-3);
    EXPECT_EQ(p.surface.nx, 140);
    EXPECT_NEAR(p.surface.pixel_mm, 0.02, 1e-15);
    EXPECT_NEAR(*std::min_element(p.surface.thickness_mm.begin(), p.surface.thickness_mm.end()), 3.0, 1e-6);
}

TEST(Micropatch, CentredIsotropicKernelGivesASymmetricLens) {
    const Micropatch p = designMicropatch(kernel(0, 0, 1.0, 0.0, 1.0), Eigen::Vector2d::Zero(), {});
    const Surface& s = p.surface;
    for (int j = 0; j < s.ny; j += 7)
        for (int i = 0; i < s.nx; i += 7) {
            EXPECT_NEAR(s.at(i, j), s.at(s.nx - 1 - i, j), 1e-5);
            EXPECT_NEAR(s.at(i, j), s.at(j, i), 1e-5);
        }
    // It focuses (the minus sign of p = -sqrt(Sigma) q + mu): a convex lens, thickest in the middle.
    EXPECT_GT(s.at(70, 70), s.at(0, 70));
}

TEST(Micropatch, TheSameGeometryInMetresGivesTheSameLens) {
    // Every length x 1e-3 (mm -> m): relief scales by 1e-3, slopes and the
    // residual not at all. Nothing in the design may hide an absolute length.
    MicropatchOptions mm, m;
    mm.light.point = m.light.point = true;
    mm.light.position_mm = Eigen::Vector3d(20.0, -30.0, 2000.0);
    m.light.position_mm = mm.light.position_mm * 1e-3;
    m.size_mm = mm.size_mm * 1e-3;
    m.distance_mm = mm.distance_mm * 1e-3;
    m.base_thickness_mm = mm.base_thickness_mm * 1e-3;
    const Micropatch a = designMicropatch(kernel(12, -7, 1.2, 0.4, 0.5), Eigen::Vector2d(3, 1), mm);
    const Micropatch b = designMicropatch(kernel(12e-3, -7e-3, 1.2e-6, 0.4e-6, 0.5e-6), Eigen::Vector2d(3e-3, 1e-3), m);
    // Thickness is stored in single precision and the corrections trace it, so
    // agreement is to float rounding (1e-7 relative), not to the last bit.
    EXPECT_NEAR(b.height_range_mm, a.height_range_mm * 1e-3, 1e-6 * a.height_range_mm * 1e-3);
    EXPECT_NEAR(b.residual_rms, a.residual_rms, 1e-6 * a.residual_rms);
    for (std::size_t k = 0; k < a.surface.thickness_mm.size(); k += 97)
        EXPECT_NEAR(b.surface.thickness_mm[k], a.surface.thickness_mm[k] * 1e-3, 3e-6 * 1e-3);
}

TEST(MicropatchBadInput, RefusesWhatNoPatchCanDo) {
    const Eigen::Vector2d c = Eigen::Vector2d::Zero();
    EXPECT_THROW(designMicropatch(kernel(0, 0, 1.0, 2.0, 1.0), c, {}), InputError);  // not positive definite
    EXPECT_THROW(designMicropatch(kernel(0, 0, -1.0, 0.0, 1.0), c, {}), InputError);
    MicropatchOptions o;
    o.distance_mm = 0.0;
    EXPECT_THROW(designMicropatch(kernel(0, 0, 1, 0, 1), c, o), InputError);
    o = {};
    o.distance_mm = -10.0;
    EXPECT_THROW(designMicropatch(kernel(0, 0, 1, 0, 1), c, o), InputError);
    o = {};
    o.facets = 1;
    EXPECT_THROW(designMicropatch(kernel(0, 0, 1, 0, 1), c, o), InputError);
    o = {};
    o.light.point = true;
    o.light.position_mm = Eigen::Vector3d(0, 0, -5);
    EXPECT_THROW(designMicropatch(kernel(0, 0, 1, 0, 1), c, o), InputError);
    // 1 m off-axis at 250 mm is a 76 degree deviation: beyond what glass can bend.
    EXPECT_THROW(designMicropatch(kernel(1000, 0, 1, 0, 1), c, {}), InputError);
}

}  // namespace
}  // namespace caustic

TEST(SeparableMap, QuantileOfTheTruncatedNormal) {
    const double k = 3.0;
    EXPECT_NEAR(caustic::truncatedNormalQuantile(0.5, k), 0.0, 1e-12);
    EXPECT_NEAR(caustic::truncatedNormalQuantile(0.2, k), -caustic::truncatedNormalQuantile(0.8, k), 1e-12);
    // Untruncated in effect at k = 8: the quantiles of N(0, 1).
    EXPECT_NEAR(caustic::truncatedNormalQuantile(0.975, 8.0), 1.959963984540054, 1e-9);
    EXPECT_NEAR(caustic::truncatedNormalQuantile(0.841344746068543, 8.0), 1.0, 1e-9);
    // Ends at -k and k.
    EXPECT_NEAR(caustic::truncatedNormalQuantile(1e-12, k), -k, 1e-3);
    // The variance factor against a numerical integral of x^2 phi(x) on [-k, k].
    double num = 0.0, den = 0.0;
    for (int i = 0; i < 200000; ++i) {
        const double x = -k + (i + 0.5) * 2.0 * k / 200000;
        const double w = std::exp(-0.5 * x * x);
        num += x * x * w;
        den += w;
    }
    EXPECT_NEAR(caustic::truncatedVarianceFactor1d(k), num / den, 1e-9);
}

TEST(SeparableMap, TracedPatchThrowsItsKernel) {
    // The docs/optics.md prototype kernel, through the smooth separable map.
    caustic::MicropatchOptions o;
    o.map = caustic::PatchMap::separable;
    caustic::Gaussian g;
    g.mean_mm = {5.0, -3.0};
    g.cov_mm2 << 1.44, 0.3, 0.3, 0.36;
    const caustic::Micropatch patch = caustic::designMicropatch(g, {0.0, 0.0}, o);
    const caustic::TraceResult r = caustic::traceMicropatch(patch, o, 400'000, 3);
    const double sigma = std::sqrt(caustic::eigenSymmetric2(g.cov_mm2).lambda_min);
    EXPECT_LT((r.mean_mm - g.mean_mm).norm(), 0.01 * sigma);
    EXPECT_LT((r.cov_mm2 - g.cov_mm2).norm() / g.cov_mm2.norm(), 0.03);
    EXPECT_EQ(caustic::parsePatchMap("separable"), caustic::PatchMap::separable);
    EXPECT_THROW(caustic::parsePatchMap("square"), caustic::InputError);
}
