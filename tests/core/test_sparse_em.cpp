// The sparse EM: closed-form M steps, recovery of a known mixture, agreement
// with the dense O(n m) EM, the monotone log-likelihood, and determinism.

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <numbers>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/decomposition/sampling.h"
#include "caustic/core/decomposition/sparse_em.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/rng.h"

namespace caustic {
namespace {

Eigen::Matrix2d rotated(double sx, double sy, double angle) {
    const Eigen::Matrix2d r = Eigen::Rotation2Dd(angle).toRotationMatrix();
    return r * Eigen::Vector2d(sx * sx, sy * sy).asDiagonal() * r.transpose();
}

// n samples of N(mean, cov) by Box-Muller through the Cholesky factor.
void drawGaussian(Rng& rng, const Eigen::Vector2d& mean, const Eigen::Matrix2d& cov, int n,
                  std::vector<Eigen::Vector2f>& out) {
    const Eigen::Matrix2d l = cov.llt().matrixL();
    for (int i = 0; i < n; ++i) {
        const double r = std::sqrt(-2.0 * std::log(1.0 - rng.uniform())), t = 2.0 * std::numbers::pi * rng.uniform();
        out.push_back((mean + l * Eigen::Vector2d(r * std::cos(t), r * std::sin(t))).cast<float>());
    }
}

double frobeniusRelative(const Eigen::Matrix2d& a, const Eigen::Matrix2d& b) { return (a - b).norm() / b.norm(); }

TEST(MStep, ClosedFormFromSums) {
    // Points (1, 0), (3, 0), (2, 2) with weight 1, offsets about a mean at 0:
    // mean (2, 2/3); covariance [[2/3, 0], [0, 8/9]].
    std::vector<Gaussian> k = {{1.0, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity()}};
    const double xs[3][2] = {{1, 0}, {3, 0}, {2, 2}};
    std::vector<double> s(6, 0.0);
    for (const auto& p : xs) {
        s[0] += 1;
        s[1] += p[0];
        s[2] += p[1];
        s[3] += p[0] * p[0];
        s[4] += p[0] * p[1];
        s[5] += p[1] * p[1];
    }
    EmOptions o;
    o.eigenvalue_floor_mm2 = 1e-9;
    EXPECT_EQ(applyMStep(s, k, o), 0);
    EXPECT_NEAR(k[0].mean_mm.x(), 2.0, 1e-12);
    EXPECT_NEAR(k[0].mean_mm.y(), 2.0 / 3.0, 1e-12);
    EXPECT_NEAR(k[0].cov_mm2(0, 0), 2.0 / 3.0, 1e-12);
    EXPECT_NEAR(k[0].cov_mm2(0, 1), 0.0, 1e-12);
    EXPECT_NEAR(k[0].cov_mm2(1, 1), 8.0 / 9.0, 1e-12);
    // Isotropic: the mean of the two variances. The floor clamps eigenvalues.
    std::vector<Gaussian> iso = {{1.0, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity()}};
    o.isotropic = true;
    applyMStep(s, iso, o);
    EXPECT_NEAR(iso[0].cov_mm2(0, 0), (2.0 / 3.0 + 8.0 / 9.0) / 2.0, 1e-12);
    EXPECT_EQ(iso[0].cov_mm2(0, 1), 0.0);
    std::vector<Gaussian> floored = {{1.0, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity()}};
    o.isotropic = false;
    o.eigenvalue_floor_mm2 = 0.8;
    applyMStep(s, floored, o);
    const SymmetricEigen2 e = eigenSymmetric2(floored[0].cov_mm2);
    EXPECT_NEAR(e.lambda_min, 0.8, 1e-12);
    EXPECT_NEAR(e.lambda_max, 8.0 / 9.0, 1e-12);
    // A kernel with no responsibility is left alone and counted.
    std::vector<double> none(6, 0.0);
    std::vector<Gaussian> starved = {{1.0, Eigen::Vector2d(5, 5), 2.0 * Eigen::Matrix2d::Identity()}};
    EXPECT_EQ(applyMStep(none, starved, o), 1);
    EXPECT_EQ(starved[0].mean_mm, Eigen::Vector2d(5, 5));
}

struct Synthetic {
    std::vector<Gaussian> truth;
    std::vector<Eigen::Vector2f> samples;
};

// Nine equal-weight kernels on a 3 x 3 grid 20 mm apart, isotropic, anisotropic
// (up to 4:1) and rotated, 40 000 samples each.
Synthetic nineKernels() {
    Synthetic s;
    Rng rng(2024);
    int k = 0;
    for (int gy = 0; gy < 3; ++gy)
        for (int gx = 0; gx < 3; ++gx, ++k) {
            const double sx = 1.0 + 0.25 * k, sy = (k % 2 ? 0.5 : 1.0) * (1.0 + 0.1 * k) / (k % 3 == 0 ? 1.0 : 2.0);
            const Gaussian g{1.0 / 9, Eigen::Vector2d(20.0 * gx + 10, 20.0 * gy + 10), rotated(sx, sy, 0.4 * k)};
            s.truth.push_back(g);
            drawGaussian(rng, g.mean_mm, g.cov_mm2, 40000, s.samples);
        }
    return s;
}

TEST(SparseEm, RecoversAKnownSeparatedMixture) {
    const Synthetic s = nineKernels();
    std::vector<Gaussian> init = s.truth;
    for (Gaussian& g : init) {
        g.mean_mm += Eigen::Vector2d(0.8, -0.6);  // off by about a sigma
        g.cov_mm2 = 3.0 * Eigen::Matrix2d::Identity();
    }
    SparseEm em(s.samples, init);
    for (int k = 0; k < 60; ++k) em.iterate();
    // Tolerances from the sampling error with 40 000 samples per kernel: the
    // mean's standard error is sigma / 200, the covariance's about 0.7 %; the
    // cut-off at 4 sigma biases the covariance by -0.3 %.
    for (std::size_t j = 0; j < s.truth.size(); ++j) {
        const Gaussian& t = s.truth[j];
        const Gaussian& g = em.kernels()[j];
        const double sigma_min = std::sqrt(eigenSymmetric2(t.cov_mm2).lambda_min);
        EXPECT_LT((g.mean_mm - t.mean_mm).norm(), 0.03 * sigma_min) << "kernel " << j;
        EXPECT_LT(frobeniusRelative(g.cov_mm2, t.cov_mm2), 0.03) << "kernel " << j;
        EXPECT_DOUBLE_EQ(g.weight, 1.0 / 9);
    }
}

// Sixteen heavily overlapping kernels (spacing 3 mm, sigma up to 1.5 mm), so
// that the cut-off matters, and a start one step from them.
struct Overlapping {
    std::vector<Eigen::Vector2f> samples;
    std::vector<Gaussian> init;
};
Overlapping overlapping() {
    Overlapping o;
    Rng rng(5);
    for (int k = 0; k < 16; ++k) {
        const Eigen::Vector2d mu(3.0 * (k % 4), 3.0 * (k / 4));
        drawGaussian(rng, mu, rotated(1.5, 0.8, k), 5000, o.samples);
        o.init.push_back({1.0 / 16, mu + Eigen::Vector2d(0.3, 0.2), 2.0 * Eigen::Matrix2d::Identity()});
    }
    return o;
}

struct Gap {
    double mean = 0.0;  // largest |mean difference| / sigma
    double cov = 0.0;   // largest relative Frobenius difference
    double ll = 0.0;    // largest log-likelihood difference
};

Gap sparseAgainstDense(double cutoff, int iterations) {
    const Overlapping o = overlapping();
    std::vector<Gaussian> dense = o.init;
    EmOptions options;
    options.cutoff = cutoff;
    SparseEm sparse(o.samples, o.init, options);
    Gap gap;
    for (int k = 0; k < iterations; ++k) {
        const EmIterationStats ds = denseEmIteration(o.samples, dense);
        const EmIterationStats ss = sparse.iterate();
        gap.ll = std::max(gap.ll, std::abs(ss.log_likelihood - ds.log_likelihood));
    }
    for (std::size_t j = 0; j < dense.size(); ++j) {
        const double sigma = std::sqrt(eigenSymmetric2(dense[j].cov_mm2).lambda_min);
        gap.mean = std::max(gap.mean, (sparse.kernels()[j].mean_mm - dense[j].mean_mm).norm() / sigma);
        gap.cov = std::max(gap.cov, frobeniusRelative(sparse.kernels()[j].cov_mm2, dense[j].cov_mm2));
    }
    return gap;
}

TEST(SparseEm, EqualsTheDenseEmWhenTheCutOffCutsNothing) {
    // At 12 sigma the neglected terms are e^-72 of a kernel's value: all that
    // separates the two is single-precision arithmetic in the sparse E step.
    const Gap gap = sparseAgainstDense(12.0, 5);
    EXPECT_LT(gap.mean, 1e-4);
    EXPECT_LT(gap.cov, 1e-4);
    EXPECT_LT(gap.ll, 1e-5);
}

TEST(SparseEm, StaysCloseToTheDenseEmAtTheDefaultCutOff) {
    // At 4 sigma each kernel drops e^-8 of its tail, about 0.3 % of its second
    // moment; over five iterations of kernels this entangled the paths part by
    // about a percent.
    const Gap gap = sparseAgainstDense(4.0, 5);
    EXPECT_LT(gap.mean, 0.01);
    EXPECT_LT(gap.cov, 0.02);
    EXPECT_LT(gap.ll, 2e-3);
}

TEST(SparseEm, OrphansAreCountedAndSkipped) {
    std::vector<Eigen::Vector2f> samples(10, Eigen::Vector2f(0, 0));
    samples.insert(samples.end(), 3, Eigen::Vector2f(10, 0));  // 10 sigma away
    SparseEm em(samples, {{1.0, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity()}});
    const EmIterationStats s = em.evaluate();
    EXPECT_EQ(s.orphans, 3);
    EXPECT_NEAR(s.log_likelihood, -std::log(2.0 * std::numbers::pi), 1e-6);  // ln N(0; 0, I) on the rest
}

TEST(SparseEm, IsotropicKernelsStayIsotropic) {
    const Synthetic s = nineKernels();
    EmOptions o;
    o.isotropic = true;
    SparseEm em(s.samples, s.truth, o);
    for (int k = 0; k < 10; ++k) em.iterate();
    for (const Gaussian& g : em.kernels()) {
        EXPECT_EQ(g.cov_mm2(0, 1), 0.0);
        EXPECT_EQ(g.cov_mm2(0, 0), g.cov_mm2(1, 1));
    }
}

TEST(SparseEm, EigenvalueFloorStopsCollapse) {
    // Samples on a line: the unfloored covariance would be singular.
    std::vector<Eigen::Vector2f> samples;
    for (int i = 0; i < 1000; ++i) samples.emplace_back(0.01f * i, 5.0f);
    EmOptions o;
    o.eigenvalue_floor_mm2 = 0.01;
    SparseEm em(samples, {{1.0, Eigen::Vector2d(5, 5), 25.0 * Eigen::Matrix2d::Identity()}}, o);
    for (int k = 0; k < 5; ++k) em.iterate();
    const SymmetricEigen2 e = eigenSymmetric2(em.kernels()[0].cov_mm2);
    EXPECT_NEAR(e.lambda_min, 0.01, 1e-12);
    EXPECT_NEAR(e.lambda_max, 100.0 / 12.0, 0.01);  // uniform on 10 mm
}

// The decomposition of the bundled camera image at a small size.
Decomposition smallCamera(int m, int iterations, std::uint64_t seed = 1, bool isotropic = false) {
    const Target t = makeTarget(loadLuminance(std::string(CAUSTIC_SOURCE_DIR) + "/examples/camera.png"), 89.6);
    DecomposeOptions o;
    o.gaussians = m;
    o.samples = 200000;
    o.iterations = iterations;
    o.seed = seed;
    o.isotropic = isotropic;
    return decompose(t, o);
}

TEST(SparseEm, LogLikelihoodNeverDecreases) {
    for (bool isotropic : {false, true}) {
        const Decomposition d = smallCamera(128, 40, 1, isotropic);
        ASSERT_EQ(d.em.size(), 41u);
        for (std::size_t k = 1; k < d.em.size(); ++k) {
            const double before = d.em[k - 1].log_likelihood, after = d.em[k].log_likelihood;
            // "Beyond rounding": the mean of 2e5 single-precision log terms.
            EXPECT_GE(after - before, -1e-6 * std::abs(before)) << "iteration " << k << (isotropic ? " isotropic" : "");
        }
        EXPECT_GT(d.em.back().log_likelihood, d.em.front().log_likelihood + 0.01);
    }
}

TEST(SparseEm, SameBitsWhateverTheThreadCount) {
    const Synthetic s = nineKernels();
    auto run = [&](int threads) {
        omp_set_num_threads(threads);
        SparseEm em(s.samples, s.truth);
        for (int k = 0; k < 3; ++k) em.iterate();
        return em.kernels();
    };
    const int saved = omp_get_max_threads();
    const auto one = run(1), two = run(2), three = run(3);
    omp_set_num_threads(saved);
    for (std::size_t j = 0; j < one.size(); ++j) {
        EXPECT_EQ(0, std::memcmp(one[j].cov_mm2.data(), two[j].cov_mm2.data(), sizeof(double) * 4));
        EXPECT_EQ(0, std::memcmp(one[j].mean_mm.data(), three[j].mean_mm.data(), sizeof(double) * 2));
    }
}

TEST(Decompose, SameSeedSameMixtureDifferentSeedDifferent) {
    const Decomposition a = smallCamera(64, 5, 9), b = smallCamera(64, 5, 9), c = smallCamera(64, 5, 10);
    ASSERT_EQ(a.mixture.gaussians.size(), 64u);
    bool all_same = true;
    for (std::size_t j = 0; j < 64; ++j) {
        EXPECT_EQ(0, std::memcmp(a.mixture.gaussians[j].mean_mm.data(), b.mixture.gaussians[j].mean_mm.data(), 16));
        EXPECT_EQ(0, std::memcmp(a.mixture.gaussians[j].cov_mm2.data(), b.mixture.gaussians[j].cov_mm2.data(), 32));
        all_same = all_same && a.mixture.gaussians[j].mean_mm == c.mixture.gaussians[j].mean_mm;
    }
    EXPECT_FALSE(all_same);
}

TEST(DecomposeBadInput, Options) {
    const Target t = makeTarget(Image(8, 8, 1.0f), 10.0);
    auto expectBad = [&](auto tweak) {
        DecomposeOptions o;
        o.samples = 1000;
        o.gaussians = 10;
        tweak(o);
        EXPECT_THROW(decompose(t, o), InputError);
    };
    expectBad([](DecomposeOptions& o) { o.gaussians = 0; });
    expectBad([](DecomposeOptions& o) { o.gaussians = -5; });
    expectBad([](DecomposeOptions& o) { o.gaussians = 1001; });  // M > N
    expectBad([](DecomposeOptions& o) { o.samples = 0; });
    expectBad([](DecomposeOptions& o) { o.iterations = -1; });
    expectBad([](DecomposeOptions& o) { o.cutoff = 0.0; });
    expectBad([](DecomposeOptions& o) { o.cutoff = 20.0; });
    expectBad([](DecomposeOptions& o) { o.width_mm = -1.0; });
    expectBad([](DecomposeOptions& o) { o.eigenvalue_floor_px2 = 0.0; });
}

}  // namespace
}  // namespace caustic
