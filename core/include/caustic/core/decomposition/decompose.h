#pragma once
// Image -> equal-weight anisotropic Gaussian mixture (docs/optics.md §1-3): sample the
// target, start from a CCVT, refine by sparse EM.

#include <cstdint>
#include <vector>

#include "caustic/core/decomposition/ccvt.h"
#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/decomposition/sparse_em.h"
#include "caustic/core/lens/target.h"
#include "caustic/core/util/progress.h"

namespace caustic {

// The target widths a lens can have (mm): outside them the EM's covariances
// underflow or overflow long before anything could be milled.
inline constexpr double kMinTargetWidthMm = 0.01;
inline constexpr double kMaxTargetWidthMm = 1e4;

struct DecomposeOptions {
    int gaussians = 1024;                    // m: kernels, one micropatch each (the paper's 32 x 32)
    std::int64_t samples = 4'000'000;        // n: points drawn in proportion to the light
    int iterations = 50;                     // EM iterations (the paper ran 50-100)
    std::uint64_t seed = 1;                  // the same seed gives the same mixture, bit for bit
    bool isotropic = false;                  // sigma^2 I kernels instead of full covariances
    double width_mm = 89.6;                  // target width on the wall (mm); height follows the aspect ratio
    double cutoff = 4.0;                     // EM Mahalanobis cut-off
    double eigenvalue_floor_px2 = 0.05;      // covariance eigenvalue floor, in target pixels squared
    int ccvt_points_per_site = 256;          // CCVT runs on a stratified subsample of this many points per site...
    std::int64_t ccvt_max_points = 1 << 20;  // ...but on no more than this many in all
    int ccvt_max_iterations = 200;           // CCVT sweeps
    int ccvt_neighbours = 8;                 // CCVT pairs each site with this many nearest sites
};

struct DecomposeTimings {
    double sampling_s = 0.0;
    double ccvt_s = 0.0;
    double init_s = 0.0;
    double em_s = 0.0;
    double total_s = 0.0;
};

struct Decomposition {
    GaussianMixture mixture;
    // Per EM pass, for the kernels before its update; the last entry is an
    // evaluation of the final kernels (so iterations + 1 entries).
    std::vector<EmIterationStats> em;
    int ccvt_iterations = 0;
    bool ccvt_converged = false;
    std::int64_t ccvt_points = 0;
    DecomposeTimings timings;
};

// Throws InputError for options out of range (m < 1, n < m, ...).
void validate(const DecomposeOptions& options);

// The whole decomposition of one target. `progress` may be empty.
Decomposition decompose(const Target& target, const DecomposeOptions& options, const Progress& progress = {});

// The initial kernels: CCVT sites with sigma the k-nearest-neighbour radius.
std::vector<Gaussian> initialKernels(const Ccvt& ccvt, std::span<const Eigen::Vector2f> points,
                                     double eigenvalue_floor_mm2);

}  // namespace caustic
