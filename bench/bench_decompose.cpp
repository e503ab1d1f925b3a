// Timed runs of the decomposition, printed as Markdown for bench/RESULTS.md.
//
//   bench_decompose [IMAGE] [--quick]
//
// 1. The main job: sampling + CCVT + 50 EM iterations at n = 4M, m = 1024.
// 2. The dense O(n m) EM baseline beside the sparse EM, same start, n = 200k.
// 3. Scaling: cost per EM iteration for n in {1M, 4M, 16M}, m in {256 ... 16384}.
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "caustic/core/decomposition/ccvt.h"
#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/decomposition/sampling.h"
#include "caustic/core/decomposition/sparse_em.h"
#include "caustic/core/io/image_io.h"

using namespace caustic;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double peakRssMb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024.0;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

struct Start {
    std::vector<Eigen::Vector2f> samples;
    std::vector<Gaussian> kernels;
    double sampling_s, ccvt_s;
    int ccvt_sweeps;
};

Start prepare(const Target& target, std::int64_t n, int m, const DecomposeOptions& o) {
    Start s;
    double t = now();
    s.samples = sampleTarget(target, n, o.seed);
    s.sampling_s = now() - t;
    t = now();
    std::int64_t budget = std::min<std::int64_t>({n, std::int64_t(m) * o.ccvt_points_per_site, o.ccvt_max_points});
    budget -= budget % m;
    const auto sub = strideSubsample(s.samples, budget);
    const Ccvt ccvt = computeCcvt(sub, m, {o.ccvt_max_iterations, o.ccvt_neighbours});
    const double p = target.pixelMm();
    s.kernels = initialKernels(ccvt, sub, o.eigenvalue_floor_px2 * p * p);
    s.ccvt_s = now() - t;
    s.ccvt_sweeps = ccvt.iterations;
    return s;
}

EmOptions emOptions(const Target& target, const DecomposeOptions& o) {
    EmOptions e;
    e.cutoff = o.cutoff;
    e.eigenvalue_floor_mm2 = o.eigenvalue_floor_px2 * target.pixelMm() * target.pixelMm();
    return e;
}

}  // namespace

int main(int argc, char** argv) {
    std::string image = "examples/camera.png";
    bool quick = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick"))
            quick = true;
        else
            image = argv[i];
    }
    const Target target = makeTarget(loadLuminance(image), 89.6);
    const DecomposeOptions defaults;
    std::printf("image %s (%d x %d), %d threads\n\n", image.c_str(), target.image.width, target.image.height,
                omp_get_max_threads());

    // 1. The main job.
    {
        DecomposeOptions o;
        if (quick) o.iterations = 10;
        const double t = now();
        const Decomposition d = decompose(target, o);
        const double total = now() - t;
        std::vector<double> per;
        for (std::size_t k = 0; k + 1 < d.em.size(); ++k) per.push_back(d.em[k].seconds);
        std::printf("## Main job: n = %lld, m = %d, %d iterations\n\n", (long long)o.samples, o.gaussians,
                    o.iterations);
        std::printf("| step | seconds |\n|---|---|\n");
        std::printf("| sampling | %.3f |\n| CCVT (%lld points, %d sweeps) + initial sigma | %.3f |\n",
                    d.timings.sampling_s, (long long)d.ccvt_points, d.ccvt_iterations,
                    d.timings.ccvt_s + d.timings.init_s);
        std::printf("| EM, %d iterations + final evaluation | %.3f |\n", o.iterations, d.timings.em_s);
        std::printf("| EM iteration, median (first, last) | %.3f (%.3f, %.3f) |\n", median(per), per.front(),
                    per.back());
        std::printf("| **total** | **%.3f** |\n\n", total);
        std::printf(
            "peak resident memory so far: %.0f MB; candidates / active kernels per sample at the end: %.1f / %.1f\n\n",
            peakRssMb(), d.em.back().mean_candidates, d.em.back().mean_active);
    }

    // 2. Dense baseline against sparse, same start.
    {
        const std::int64_t n = 200'000;
        const int m = 1024;
        const Start s = prepare(target, n, m, defaults);
        const EmOptions e = emOptions(target, defaults);
        std::vector<Gaussian> dense_kernels = s.kernels;
        std::vector<double> dense_t, sparse_t;
        const int reps = quick ? 2 : 3;
        for (int k = 0; k < reps; ++k) dense_t.push_back(denseEmIteration(s.samples, dense_kernels, e).seconds);
        SparseEm sparse(s.samples, s.kernels, e);
        for (int k = 0; k < reps; ++k) sparse_t.push_back(sparse.iterate().seconds);
        const double d = median(dense_t), sp = median(sparse_t);
        std::printf("## Dense O(n m) EM against sparse EM: n = %lld, m = %d, same start, median of %d iterations\n\n",
                    (long long)n, m, reps);
        std::printf("| EM | s / iteration | ns / sample |\n|---|---|---|\n");
        std::printf("| dense | %.4f | %.1f |\n| sparse | %.4f | %.1f |\n", d, 1e9 * d / n, sp, 1e9 * sp / n);
        std::printf("\nspeed-up: **%.0fx** at n = %lld (dense extrapolated to n = 4M: %.1f s / iteration)\n\n", d / sp,
                    (long long)n, d * 4e6 / n);
    }

    // 3. Scaling.
    {
        std::vector<std::int64_t> ns = {1'000'000, 4'000'000, 16'000'000};
        std::vector<int> ms = {256, 1024, 4096, 16384};
        if (quick) {
            ns = {1'000'000};
            ms = {256, 1024};
        }
        const int iterations = quick ? 3 : 8;
        std::printf("## Scaling: seconds per EM iteration (median of iterations 3..%d), after sampling + CCVT\n\n",
                    iterations);
        std::printf(
            "| n | m | s / iteration | ns / sample | candidates / sample | active / sample | CCVT s (sweeps) |\n");
        std::printf("|---|---|---|---|---|---|---|\n");
        for (std::int64_t n : ns)
            for (int m : ms) {
                const Start s = prepare(target, n, m, defaults);
                SparseEm em(s.samples, s.kernels, emOptions(target, defaults));
                std::vector<double> t;
                EmIterationStats last;
                for (int k = 0; k < iterations; ++k) {
                    last = em.iterate();
                    if (k >= 2) t.push_back(last.seconds);
                }
                const double md = median(t);
                std::printf("| %lldM | %d | %.4f | %.1f | %.1f | %.1f | %.2f (%d) |\n", (long long)(n / 1'000'000), m,
                            md, 1e9 * md / n, last.mean_candidates, last.mean_active, s.ccvt_s, s.ccvt_sweeps);
                std::fflush(stdout);
            }
        std::printf("\npeak resident memory: %.0f MB\n", peakRssMb());
    }
    return 0;
}
