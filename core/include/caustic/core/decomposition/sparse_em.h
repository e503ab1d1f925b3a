#pragma once
// Expectation maximisation for an equal-weight Gaussian mixture over millions of
// samples, touching only the kernels near each sample (docs/optics.md §3).

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/decomposition/kernel_grid.h"

namespace caustic {

struct EmOptions {
    double cutoff = 4.0;                 // Mahalanobis radius past which a kernel ignores a sample
    double eigenvalue_floor_mm2 = 1e-4;  // no covariance eigenvalue below this (mm^2); keeps kernels from collapsing
    bool isotropic = false;              // fit sigma^2 I (the paper's Figure 4) instead of a full covariance
    double cell_factor =
        0.25;  // grid cell side, as a fraction of the median kernel's cut-off half-width (bench/RESULTS.md)
};

struct EmIterationStats {
    // Mean over the covered samples of ln f(x), f the mixture density in mm^-2,
    // for the kernels as they were before this iteration's update.
    double log_likelihood = 0.0;
    std::int64_t orphans = 0;      // samples with no kernel within the cut-off: skipped
    int starved_kernels = 0;       // kernels no sample reached: left as they were
    double mean_candidates = 0.0;  // kernels tested per sample (the index's cost)
    double mean_active = 0.0;      // kernels within the cut-off per sample
    double seconds = 0.0;
};

// The solver keeps the kernels, the spatial index and the accumulators between
// iterations. Weights stay at 1/m (equal light, so equal patches). Samples are
// summed in fixed blocks whose partial sums are added in order, so the result is
// the same bits whatever the number of threads.
class SparseEm {
  public:
    SparseEm(std::span<const Eigen::Vector2f> samples, std::vector<Gaussian> initial, EmOptions options = {});

    // One fused E + M pass over the samples.
    EmIterationStats iterate();
    // The log-likelihood of the current kernels, without updating them.
    EmIterationStats evaluate();

    const std::vector<Gaussian>& kernels() const { return kernels_; }
    const EmOptions& options() const { return options_; }

  private:
    EmIterationStats pass(bool update);
    void buildIndex();

    std::span<const Eigen::Vector2f> samples_;
    std::vector<Gaussian> kernels_;
    EmOptions options_;
    Eigen::Vector2d lo_, hi_;  // bounding box of the samples

    KernelGrid index_;

    int blocks_ = 1;
    std::vector<double> accumulators_;  // blocks x kernels x 6
};

// Applies the M step to `kernels` from summed responsibilities: for kernel j,
// sums[6j .. 6j+5] = (sum r, sum r dx, sum r dy, sum r dx^2, sum r dx dy, sum r dy^2)
// with d = x - mean_j. Returns the number of kernels left unchanged for lack of
// responsibility. Shared by the sparse solver and the dense baseline.
int applyMStep(std::span<const double> sums, std::vector<Gaussian>& kernels, const EmOptions& options);

// Reference: one O(n m) iteration of the same EM, every sample against every
// kernel, no cut-off (the baseline of bench/ and a check in tests/).
EmIterationStats denseEmIteration(std::span<const Eigen::Vector2f> samples, std::vector<Gaussian>& kernels,
                                  const EmOptions& options = {});

}  // namespace caustic
