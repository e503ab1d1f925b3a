#include "caustic/core/decomposition/decompose.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>

#include "caustic/core/decomposition/sampling.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::vector<Gaussian> initialKernels(const Ccvt& ccvt, std::span<const Eigen::Vector2f> points,
                                     double eigenvalue_floor_mm2) {
    const std::vector<double> radii = knnRadii(points, ccvt);
    const double weight = 1.0 / static_cast<double>(ccvt.sites.size());
    std::vector<Gaussian> kernels(ccvt.sites.size());
    for (std::size_t i = 0; i < kernels.size(); ++i) {
        const double var = std::max(radii[i] * radii[i], eigenvalue_floor_mm2);
        kernels[i] = {weight, ccvt.sites[i], var * Eigen::Matrix2d::Identity()};
    }
    return kernels;
}

Decomposition decompose(const Target& target, const DecomposeOptions& o, const Progress& progress) {
    validate(o);
    const auto t_start = std::chrono::steady_clock::now();
    auto report = [&](std::string_view stage, double f) {
        if (progress) progress(stage, f);
    };
    Decomposition out;
    out.mixture.width_mm = target.width_mm;
    out.mixture.height_mm = target.height_mm;

    auto t0 = std::chrono::steady_clock::now();
    report("sampling", 0.0);
    const std::vector<Eigen::Vector2f> samples = sampleTarget(target, o.samples, o.seed);
    report("sampling", 1.0);
    out.timings.sampling_s = secondsSince(t0);
    spdlog::debug("drew {} samples in {:.3f} s", samples.size(), out.timings.sampling_s);

    t0 = std::chrono::steady_clock::now();
    const std::int64_t budget = std::min<std::int64_t>(
        {o.samples, static_cast<std::int64_t>(o.gaussians) * o.ccvt_points_per_site, o.ccvt_max_points});
    // A whole number of points per site, so that every site holds exactly as many.
    const std::int64_t ccvt_count = std::max<std::int64_t>(o.gaussians, budget - budget % o.gaussians);
    const std::vector<Eigen::Vector2f> sub = strideSubsample(samples, ccvt_count);
    const Ccvt ccvt =
        computeCcvt(sub, o.gaussians, {o.ccvt_max_iterations, o.ccvt_neighbours}, [&](double f) { report("ccvt", f); });
    report("ccvt", 1.0);
    out.ccvt_iterations = ccvt.iterations;
    out.ccvt_converged = ccvt.converged;
    out.ccvt_points = static_cast<std::int64_t>(sub.size());
    out.timings.ccvt_s = secondsSince(t0);
    spdlog::debug("CCVT: {} sites on {} points, {} sweeps, {}, {:.3f} s", o.gaussians, sub.size(), ccvt.iterations,
                  ccvt.converged ? "converged" : "not converged", out.timings.ccvt_s);

    t0 = std::chrono::steady_clock::now();
    const double pixel = target.pixelMm();
    EmOptions em_options;
    em_options.cutoff = o.cutoff;
    em_options.eigenvalue_floor_mm2 = o.eigenvalue_floor_px2 * pixel * pixel;
    em_options.isotropic = o.isotropic;
    std::vector<Gaussian> init = initialKernels(ccvt, sub, em_options.eigenvalue_floor_mm2);
    out.timings.init_s = secondsSince(t0);

    t0 = std::chrono::steady_clock::now();
    SparseEm em(samples, std::move(init), em_options);
    for (int k = 0; k < o.iterations; ++k) {
        out.em.push_back(em.iterate());
        const EmIterationStats& s = out.em.back();
        spdlog::debug(
            "EM {:3d}: log-likelihood {:.6f}, orphans {}, {:.1f} candidates / {:.1f} active per sample, {:.3f} s", k,
            s.log_likelihood, s.orphans, s.mean_candidates, s.mean_active, s.seconds);
        report("em", static_cast<double>(k + 1) / (o.iterations + 1));
    }
    out.em.push_back(em.evaluate());
    report("em", 1.0);
    out.timings.em_s = secondsSince(t0);
    out.mixture.gaussians = em.kernels();
    out.timings.total_s = secondsSince(t_start);
    return out;
}

}  // namespace caustic
