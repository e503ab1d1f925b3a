#include "caustic/core/decomposition/sparse_em.h"

#include <omp.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string>

#include "caustic/core/util/error.h"

namespace caustic {
namespace {

constexpr int kStride = 6;  // accumulator doubles per kernel

// A kernel that sees a sample: its value there and the offset from its mean.
struct Active {
    int kernel;
    float v, dx, dy;
};

// Kernel parameters in the form the E step needs.
struct KernelTerms {
    double ia, ib, ic;  // inverse covariance [[ia, ib], [ib, ic]]
    double log_norm;    // ln(weight / (2 pi sqrt(det)))
};

KernelTerms kernelTerms(const Gaussian& g) {
    const double a = g.cov_mm2(0, 0), b = 0.5 * (g.cov_mm2(0, 1) + g.cov_mm2(1, 0)), c = g.cov_mm2(1, 1);
    const double det = a * c - b * b;
    return {c / det, -b / det, a / det, std::log(g.weight) - std::log(2.0 * std::numbers::pi) - 0.5 * std::log(det)};
}

// e^t for t in [-c^2/2, 0], to about 1e-7 relative: 2^i 2^f with i the nearest
// integer to t log2(e) and a degree-7 Taylor polynomial for 2^f, |f| <= 1/2.
// Plain arithmetic and bit operations, so loops over it vectorise.
inline float expNegative(float t) {
    float y = t * 1.44269504f;
    y = y < -125.0f ? -125.0f : y;
    const float r = (y + 12582912.0f) - 12582912.0f;  // round to nearest (1.5 * 2^23 trick)
    const float f = (y - r) * 0.693147181f;           // in [-ln2/2, ln2/2]
    const float p =
        1.0f +
        f * (1.0f +
             f * (0.5f + f * (1.0f / 6 + f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720 + f * (1.0f / 5040)))))));
    const int bits = (static_cast<int>(r) + 127) << 23;
    return p * std::bit_cast<float>(bits);
}

// The kernel values of `count` candidates at (x, y): the Mahalanobis test and
// the exponential, zero beyond the cut-off, with no branch, so it vectorises.
__attribute__((target_clones("avx2", "default"))) void kernelValues(
    int count, float x, float y, const float* __restrict mx, const float* __restrict my, const float* __restrict ia,
    const float* __restrict ib2, const float* __restrict ic, const float* __restrict norm, float c2,
    float* __restrict v) {
    for (int k = 0; k < count; ++k) {
        const float dx = x - mx[k], dy = y - my[k];
        const float q = ia[k] * dx * dx + ib2[k] * dx * dy + ic[k] * dy * dy;
        const float e = norm[k] * expNegative(-0.5f * (q < c2 ? q : c2));
        v[k] = q < c2 ? e : 0.0f;
    }
}

// Samples are split into a number of blocks that depends on n alone; each
// block sums into its own accumulators; the blocks are then added in order.
int blockCount(std::size_t n) { return static_cast<int>(std::clamp<std::size_t>(n / 65536, 1, 32)); }

// The fused pass shared by the sparse solver and the dense baseline.
// `visit(x, y, scratch, out)` writes the kernels that see sample (x, y) to
// `out` (room for `max_candidates`), with their unnormalised responsibilities,
// and returns {kernels written, kernels tested}; `scratch` holds
// `max_candidates` floats.
template <class Visit>
EmIterationStats blockedPass(std::span<const Eigen::Vector2f> samples, int m, int blocks, bool update,
                             std::size_t max_candidates, std::vector<double>& acc, std::vector<double>& sums,
                             Visit&& visit) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t n = samples.size();
    const std::size_t stride = static_cast<std::size_t>(m) * kStride;
    if (update) acc.assign(stride * blocks, 0.0);
    std::vector<double> ll(blocks, 0.0);
    std::vector<std::int64_t> orphans(blocks, 0), candidates(blocks, 0), actives(blocks, 0);

#pragma omp parallel
    {
        std::vector<Active> act(std::max<std::size_t>(max_candidates, 1));
        std::vector<float> scratch(std::max<std::size_t>(max_candidates, 1));
#pragma omp for schedule(dynamic, 1)
        for (int b = 0; b < blocks; ++b) {
            const std::size_t begin = n * b / blocks, end = n * (b + 1) / blocks;
            double* a = update ? acc.data() + stride * b : nullptr;
            double block_ll = 0.0;
            std::int64_t block_orphans = 0, block_candidates = 0, block_actives = 0;
            for (std::size_t i = begin; i < end; ++i) {
                const auto [count, tested] = visit(samples[i].x(), samples[i].y(), scratch.data(), act.data());
                block_candidates += tested;
                double total = 0.0;
                for (int k = 0; k < count; ++k) total += act[k].v;
                if (!(total > 0.0)) {
                    ++block_orphans;
                    continue;
                }
                block_actives += count;
                block_ll += std::log(total);
                if (!update) continue;
                const double inv = 1.0 / total;
                for (int k = 0; k < count; ++k) {
                    const Active& e = act[k];
                    const double r = e.v * inv, dx = e.dx, dy = e.dy;
                    double* s = a + static_cast<std::size_t>(e.kernel) * kStride;
                    s[0] += r;
                    s[1] += r * dx;
                    s[2] += r * dy;
                    s[3] += r * dx * dx;
                    s[4] += r * dx * dy;
                    s[5] += r * dy * dy;
                }
            }
            ll[b] = block_ll;
            orphans[b] = block_orphans;
            candidates[b] = block_candidates;
            actives[b] = block_actives;
        }
    }

    EmIterationStats stats;
    double total_ll = 0.0;
    std::int64_t total_candidates = 0, total_actives = 0;
    for (int b = 0; b < blocks; ++b) {
        total_ll += ll[b];
        stats.orphans += orphans[b];
        total_candidates += candidates[b];
        total_actives += actives[b];
    }
    const auto covered = static_cast<double>(n - static_cast<std::size_t>(stats.orphans));
    stats.log_likelihood = covered > 0 ? total_ll / covered : -std::numeric_limits<double>::infinity();
    stats.mean_candidates = n ? double(total_candidates) / double(n) : 0.0;
    stats.mean_active = n ? double(total_actives) / double(n) : 0.0;
    if (update) {
        sums.assign(stride, 0.0);
        for (int b = 0; b < blocks; ++b) {
            const double* a = acc.data() + stride * b;
            for (std::size_t k = 0; k < stride; ++k) sums[k] += a[k];
        }
    }
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
}

void checkInitial(std::span<const Eigen::Vector2f> samples, const std::vector<Gaussian>& kernels,
                  const EmOptions& options) {
    if (samples.empty()) throw InputError("EM needs at least one sample");
    if (kernels.empty()) throw InputError("EM needs at least one kernel");
    // Up to 12 standard deviations: e^(-72) is far below anything that matters,
    // and the fast exponential's range covers it.
    if (!(options.cutoff > 0.0) || options.cutoff > 12.0)
        throw InputError("EM cut-off must be in (0, 12] standard deviations, got " + std::to_string(options.cutoff));
    if (!(options.eigenvalue_floor_mm2 > 0.0))
        throw InputError("EM eigenvalue floor must be positive, got " + std::to_string(options.eigenvalue_floor_mm2));
    for (std::size_t j = 0; j < kernels.size(); ++j) {
        checkCovariance(kernels[j].cov_mm2, "initial kernel " + std::to_string(j));
        if (!(kernels[j].weight > 0.0)) throw InputError("initial kernel " + std::to_string(j) + " has no weight");
    }
}

}  // namespace

int applyMStep(std::span<const double> sums, std::vector<Gaussian>& kernels, const EmOptions& options) {
    int starved = 0;
    const double floor = options.eigenvalue_floor_mm2;
    for (std::size_t j = 0; j < kernels.size(); ++j) {
        const double* s = sums.data() + j * kStride;
        const double r = s[0];
        // Less than a millionth of a sample's worth: nothing to estimate from.
        if (!(r > 1e-6)) {
            ++starved;
            continue;
        }
        const double mx = s[1] / r, my = s[2] / r;
        Gaussian& g = kernels[j];
        g.mean_mm += Eigen::Vector2d(mx, my);
        Eigen::Matrix2d cov;
        cov(0, 0) = s[3] / r - mx * mx;
        cov(0, 1) = cov(1, 0) = s[4] / r - mx * my;
        cov(1, 1) = s[5] / r - my * my;
        if (options.isotropic) {
            const double var = std::max(0.5 * (cov(0, 0) + cov(1, 1)), floor);
            g.cov_mm2 = var * Eigen::Matrix2d::Identity();
            continue;
        }
        // The maximiser under an eigenvalue floor clamps the eigenvalues of the
        // sample covariance, so the floor keeps the step an (constrained) M step.
        const SymmetricEigen2 e = eigenSymmetric2(cov);
        const double lo = std::max(e.lambda_min, floor), hi = std::max(e.lambda_max, floor);
        g.cov_mm2 = lo * Eigen::Matrix2d::Identity() + (hi - lo) * (e.major * e.major.transpose());
    }
    return starved;
}

SparseEm::SparseEm(std::span<const Eigen::Vector2f> samples, std::vector<Gaussian> initial, EmOptions options)
    : samples_(samples), kernels_(std::move(initial)), options_(options) {
    checkInitial(samples_, kernels_, options_);
    Eigen::Vector2f lo = samples_[0], hi = samples_[0];
    for (const auto& p : samples_) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    lo_ = lo.cast<double>();
    hi_ = hi.cast<double>();
    blocks_ = blockCount(samples_.size());
}

void SparseEm::buildIndex() {
    // The E step measures offsets from single-precision means; holding the means
    // at single precision makes the M step's update exact about them.
    for (Gaussian& g : kernels_) g.mean_mm = g.mean_mm.cast<float>().cast<double>();
    index_ = buildKernelGrid(kernels_, lo_, hi_, options_.cutoff, options_.cell_factor);
}

EmIterationStats SparseEm::pass(bool update) {
    const auto t0 = std::chrono::steady_clock::now();
    buildIndex();
    const KernelGrid& ix = index_;
    const float c2 = static_cast<float>(options_.cutoff * options_.cutoff);
    // Per sample: the quadratic forms of every candidate in one vectorisable
    // loop, then the kernel values (zero beyond the cut-off) in another, then a
    // branch-free compaction of the kernels that see the sample.
    auto visit = [&](float x, float y, float* v, Active* out) -> std::pair<int, int> {
        const std::size_t cell = ix.cellOf(x, y);
        const int begin = ix.start[cell], count = ix.start[cell + 1] - begin;
        const float *mx = ix.mx.data() + begin, *my = ix.my.data() + begin;
        const int* kernel = ix.kernel.data() + begin;
        kernelValues(count, x, y, mx, my, ix.ia.data() + begin, ix.ib2.data() + begin, ix.ic.data() + begin,
                     ix.norm.data() + begin, c2, v);
        int n = 0;
        for (int k = 0; k < count; ++k) {
            out[n] = {kernel[k], v[k], x - mx[k], y - my[k]};
            n += v[k] > 0.0f;
        }
        return {n, count};
    };
    std::vector<double> sums;
    EmIterationStats stats = blockedPass(samples_, static_cast<int>(kernels_.size()), blocks_, update,
                                         index_.max_per_cell, accumulators_, sums, visit);
    if (update) stats.starved_kernels = applyMStep(sums, kernels_, options_);
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
}

EmIterationStats SparseEm::iterate() { return pass(true); }
EmIterationStats SparseEm::evaluate() { return pass(false); }

EmIterationStats denseEmIteration(std::span<const Eigen::Vector2f> samples, std::vector<Gaussian>& kernels,
                                  const EmOptions& options) {
    checkInitial(samples, kernels, options);
    const auto t0 = std::chrono::steady_clock::now();
    const int m = static_cast<int>(kernels.size());
    std::vector<KernelTerms> terms(m);
    for (int j = 0; j < m; ++j) terms[j] = kernelTerms(kernels[j]);
    // Double precision throughout, and std::exp: the reference the sparse
    // solver's single-precision shortcuts are measured against.
    auto visit = [&](float xf, float yf, float*, Active* out) -> std::pair<int, int> {
        const double x = xf, y = yf;
        for (int j = 0; j < m; ++j) {
            const double dx = x - kernels[j].mean_mm.x(), dy = y - kernels[j].mean_mm.y();
            const KernelTerms& t = terms[j];
            const double d2 = t.ia * dx * dx + 2.0 * t.ib * dx * dy + t.ic * dy * dy;
            out[j] = {j, static_cast<float>(std::exp(t.log_norm - 0.5 * d2)), static_cast<float>(dx),
                      static_cast<float>(dy)};
        }
        return {m, m};
    };
    std::vector<double> acc, sums;
    EmIterationStats stats = blockedPass(samples, m, blockCount(samples.size()), true, m, acc, sums, visit);
    stats.starved_kernels = applyMStep(sums, kernels, options);
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return stats;
}

}  // namespace caustic
