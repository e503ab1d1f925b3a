// Assignment and annealing at the sizes the issue names: the exact assignment
// at m = 1024 against the k-d split, and annealing for m = 16384 cells.
// Prints Markdown rows for bench/RESULTS.md.
#include <chrono>
#include <cmath>
#include <cstdio>

#include "caustic/core/lens/annealing.h"
#include "caustic/core/lens/assignment.h"
#include "caustic/core/lens/patch_grid.h"
#include "caustic/core/util/rng.h"

using namespace caustic;

namespace {

double seconds(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// Kernel means as a picture would give them: the cells pulled towards two
// bright spots, with jitter.
std::vector<Eigen::Vector2d> syntheticMeans(const PatchGrid& grid, std::uint64_t seed) {
    Rng rng(seed);
    const double w = grid.widthMm(), h = grid.heightMm();
    const Eigen::Vector2d a(0.3 * w, 0.6 * h), b(0.7 * w, 0.35 * h);
    std::vector<Eigen::Vector2d> means;
    for (const Eigen::Vector2d& c : grid.centresMm()) {
        Eigen::Vector2d p = c;
        for (const Eigen::Vector2d& s : {a, b}) {
            const Eigen::Vector2d d = s - c;
            p += 0.25 * d * std::exp(-d.squaredNorm() / (0.08 * w * w));
        }
        p += grid.patch_mm * Eigen::Vector2d(rng.uniform() - 0.5, rng.uniform() - 0.5);
        means.push_back(p);
    }
    return means;
}

}  // namespace

int main() {
    std::printf("| m | step | time | result |\n| --- | --- | --- | --- |\n");
    for (int side : {32, 64}) {
        const int m = side * side;
        const PatchGrid grid = makePatchGrid(m, side, side, 89.6 / side, {44.8, 44.8});
        const std::vector<Eigen::Vector2d> means = syntheticMeans(grid, 1);
        const std::vector<Eigen::Vector2d> centres = grid.centresMm();
        std::vector<int> start;
        for (int exact_max : {1024, 256}) {
            if (m <= 1024 || exact_max < m) {
                const auto t = std::chrono::steady_clock::now();
                const std::vector<int> a = assignKernels(centres, side, side, means, {exact_max});
                const double s = seconds(t);
                std::printf("| %d | assignment, exact blocks of <= %d | %.3f s | cost %.1f mm^2 |\n", m, exact_max, s,
                            assignmentCost(centres, means, a));
                if (start.empty() || exact_max == 1024) start = a;
            }
        }
        const int cells = m <= 1024 ? m : 16384;
        (void)cells;
        const auto t = std::chrono::steady_clock::now();
        const AnnealResult r = anneal(grid, means, start, std::vector<double>(m, 3.0), LensOptics{}, AnnealOptions{});
        std::printf("| %d | annealing, 200 sweeps | %.3f s | E %.4g -> %.4g, %lld of %lld swaps kept |\n", m,
                    seconds(t), r.energy.front(), r.energy.back(), static_cast<long long>(r.accepted),
                    static_cast<long long>(r.proposals));
    }
    // The size the issue names for annealing alone.
    {
        const int side = 128, m = side * side;
        const PatchGrid grid = makePatchGrid(m, side, side, 0.7, {44.8, 44.8});
        const std::vector<Eigen::Vector2d> means = syntheticMeans(grid, 2);
        auto t = std::chrono::steady_clock::now();
        const std::vector<int> start = assignKernels(grid.centresMm(), side, side, means, {1024});
        std::printf("| %d | assignment, exact blocks of <= 1024 | %.3f s | cost %.1f mm^2 |\n", m, seconds(t),
                    assignmentCost(grid.centresMm(), means, start));
        t = std::chrono::steady_clock::now();
        const AnnealResult r = anneal(grid, means, start, std::vector<double>(m, 3.0), LensOptics{}, AnnealOptions{});
        std::printf("| %d | annealing, 200 sweeps | %.3f s | E %.4g -> %.4g, %lld of %lld swaps kept |\n", m,
                    seconds(t), r.energy.front(), r.energy.back(), static_cast<long long>(r.accepted),
                    static_cast<long long>(r.proposals));
    }
    return 0;
}
