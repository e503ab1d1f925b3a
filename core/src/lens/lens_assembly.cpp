#include "caustic/core/lens/lens_assembly.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <sstream>
#include <tuple>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "caustic/core/lens/gradient_integration.h"
#include "caustic/core/lens/micropatch.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

MicropatchOptions micropatchOptions(const AssemblyOptions& o) {
    MicropatchOptions po;
    po.size_mm = o.patch_mm;
    po.facets = facetsPerPatch(o);
    po.distance_mm = o.optics.distance_mm;
    po.ior = o.optics.ior;
    po.reflective = o.optics.reflective;
    po.truncation_sigmas = o.truncation_sigmas;
    po.map = o.patch_map;
    po.base_thickness_mm = o.base_thickness_mm;
    po.light = o.optics.light;
    po.refinements = o.patch_refinements;
    po.moment_corrections = o.moment_corrections;
    po.correction_photons = o.correction_photons;
    return po;
}

ProxyHeights optimiseHeights(const PatchGrid& grid, const std::vector<Eigen::Vector2d>& means,
                             const std::vector<int>& kernel_of_cell, const LensOptics& optics, double base,
                             int rounds) {
    const int m = grid.cells();
    const std::vector<Eigen::Vector2d> centres = grid.centresMm();
    ProxyHeights out;
    out.thickness_mm.assign(m, base);
    out.gradients.resize(m);
    auto aim = [&]() {
        for (int c = 0; c < m; ++c)
            if (!proxyGradient(centres[c], out.thickness_mm[c], means[kernel_of_cell[c]], optics, out.gradients[c])) {
                std::ostringstream msg;
                msg << "the patch at (" << centres[c].x() << ", " << centres[c].y()
                    << ") mm cannot reach its kernel: the deviation is too large";
                throw InputError(msg.str());
            }
    };
    aim();
    const GradientIntegrator integrator(grid.cols, grid.rows);
    std::vector<double> gx(m), gy(m), h;
    for (int round = 0; round < rounds; ++round) {
        for (int c = 0; c < m; ++c) {
            gx[c] = out.gradients[c].x();
            gy[c] = out.gradients[c].y();
        }
        // The edge equations h_c' - h_c = a (g_c + g_c') / 2 are exactly the
        // midpoint conditions of two planes through their cells' centres.
        out.residual_rms.push_back(integrator.integrate(gx, gy, grid.patch_mm, h));
        double lowest = std::numeric_limits<double>::infinity();
        for (int c = 0; c < m; ++c)
            lowest = std::min(lowest, h[c] - 0.5 * grid.patch_mm * (std::abs(gx[c]) + std::abs(gy[c])));
        for (int c = 0; c < m; ++c) out.thickness_mm[c] = base + h[c] - lowest;
        aim();
    }
    return out;
}

namespace {

// Slopes of the placed patches, sample by sample, differenced inside each
// patch only (central inside, one-sided at the patch's edges).
void patchSlopes(const Surface& s, int facets, std::vector<double>& gx, std::vector<double>& gy) {
    const std::size_t count = static_cast<std::size_t>(s.nx) * s.ny;
    gx.assign(count, 0.0);
    gy.assign(count, 0.0);
    const double p = s.pixel_mm;
#pragma omp parallel for schedule(static)
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) {
            const int li = i % facets, lj = j % facets;
            const int i0 = li == 0 ? i : i - 1, i1 = li == facets - 1 ? i : i + 1;
            const int j0 = lj == 0 ? j : j - 1, j1 = lj == facets - 1 ? j : j + 1;
            const std::size_t k = static_cast<std::size_t>(j) * s.nx + i;
            gx[k] = (static_cast<double>(s.at(i1, j)) - s.at(i0, j)) / ((i1 - i0) * p);
            gy[k] = (static_cast<double>(s.at(i, j1)) - s.at(i, j0)) / ((j1 - j0) * p);
        }
}

// Offsets for the placed patches (cell-sized blocks of `s`) that make
// neighbouring patches meet across their shared borders in least squares:
// across each border, the step between the two edge samples should equal what
// the patches' own edge slopes predict. Only the patches' offsets change, not
// their shapes. Returns the RMS border step before and after (mm).
std::pair<double, double> levelPatches(Surface& s, const PatchGrid& grid, int n) {
    const int m = grid.cells();
    const double p = s.pixel_mm;
    struct Edge {
        int a, b;
        double want;  // o_b - o_a
    };
    std::vector<Edge> edges;
    double before = 0.0;
    std::size_t samples = 0;
    for (int c = 0; c < m; ++c) {
        const int col = c % grid.cols, row = c / grid.cols;
        const int i0 = col * n, j0 = row * n;
        for (int dir = 0; dir < 2; ++dir) {
            if (dir == 0 && col + 1 >= grid.cols) continue;
            if (dir == 1 && row + 1 >= grid.rows) continue;
            double want = 0.0;
            for (int k = 0; k < n; ++k) {
                // Samples A1 A0 | B0 B1 across the border.
                auto at = [&](int step) -> double {  // step -2, -1 in a; 0, 1 in b
                    return dir == 0 ? s.at(i0 + n + step, j0 + k) : s.at(i0 + k, j0 + n + step);
                };
                const double a1 = at(-2), a0 = at(-1), b0 = at(0), b1 = at(1);
                const double predicted = 0.5 * ((a0 - a1) + (b1 - b0));
                want += predicted - (b0 - a0);
                before += (b0 - a0 - predicted) * (b0 - a0 - predicted);
                ++samples;
            }
            edges.push_back({c, dir == 0 ? c + 1 : c + grid.cols, want / n});
        }
    }
    (void)p;
    if (edges.empty()) return {0.0, 0.0};
    // Normal equations of sum (o_b - o_a - want)^2 with o_0 pinned to 0.
    std::vector<Eigen::Triplet<double>> t;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(m);
    for (const Edge& e : edges) {
        t.emplace_back(e.a, e.a, 1.0);
        t.emplace_back(e.b, e.b, 1.0);
        t.emplace_back(e.a, e.b, -1.0);
        t.emplace_back(e.b, e.a, -1.0);
        rhs[e.a] -= e.want;
        rhs[e.b] += e.want;
    }
    t.emplace_back(0, 0, 1.0);  // pins the free constant
    Eigen::SparseMatrix<double> L(m, m);
    L.setFromTriplets(t.begin(), t.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(L);
    const Eigen::VectorXd o = solver.solve(rhs);
    for (int c = 0; c < m; ++c) {
        const int i0 = (c % grid.cols) * n, j0 = (c / grid.cols) * n;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) s.at(i0 + i, j0 + j) = static_cast<float>(s.at(i0 + i, j0 + j) + o[c]);
    }
    double after = 0.0;
    for (const Edge& e : edges) {
        const int col = e.a % grid.cols, row = e.a / grid.cols;
        const bool right = e.b == e.a + 1;
        const int i0 = col * n, j0 = row * n;
        for (int k = 0; k < n; ++k) {
            auto at = [&](int step) -> double {
                return right ? s.at(i0 + n + step, j0 + k) : s.at(i0 + k, j0 + n + step);
            };
            const double d = at(0) - at(-1) - 0.5 * ((at(-1) - at(-2)) + (at(1) - at(0)));
            after += d * d;
        }
    }
    return {std::sqrt(before / samples), std::sqrt(after / samples)};
}

void surfaceStats(Assembly& a) {
    const Surface& s = a.surface;
    const auto [lo, hi] = std::minmax_element(s.thickness_mm.begin(), s.thickness_mm.end());
    a.depth_range_mm = *hi - *lo;
    double steepest = 0.0;
    for (int j = 0; j + 1 < s.ny; ++j)
        for (int i = 0; i + 1 < s.nx; ++i) {
            const double dx = (s.at(i + 1, j) - s.at(i, j)) / s.pixel_mm;
            const double dy = (s.at(i, j + 1) - s.at(i, j)) / s.pixel_mm;
            steepest = std::max(steepest, std::hypot(dx, dy));
        }
    a.steepest_slope = steepest;
}

}  // namespace

Assembly assembleLens(const GaussianMixture& mixture, const AssemblyOptions& o, const Progress& progress) {
    const auto start = Clock::now();
    validate(o);
    const int m = static_cast<int>(mixture.gaussians.size());
    if (m < 1) throw InputError("the mixture has no kernels");
    if (!(mixture.width_mm > 0.0) || !(mixture.height_mm > 0.0))
        throw InputError("the mixture has no target rectangle");
    const int facets = facetsPerPatch(o);
    validateSurfaceSize(o, m);
    auto report = [&](std::string_view stage, double f) {
        if (progress) progress(stage, f);
    };

    Assembly a;
    const Eigen::Vector2d centre(0.5 * mixture.width_mm, 0.5 * mixture.height_mm);
    a.grid = o.rows ? makePatchGrid(m, o.rows, o.cols, o.patch_mm, centre)
                    : makePatchGrid(m, mixture.width_mm / mixture.height_mm, o.patch_mm, centre);
    std::vector<Eigen::Vector2d> means(m);
    for (int k = 0; k < m; ++k) means[k] = mixture.gaussians[k].mean_mm;

    // 1. The linear assignment.
    auto t = Clock::now();
    report("assign", 0.0);
    const std::vector<Eigen::Vector2d> centres = a.grid.centresMm();
    const std::vector<int> start_assignment = assignKernels(centres, a.grid.rows, a.grid.cols, means, o.assignment);
    a.assignment_cost_mm2 = assignmentCost(centres, means, start_assignment);
    a.timings.assignment_s = since(t);

    // 2. Annealing, the proxies at the base thickness.
    t = Clock::now();
    report("anneal", 0.0);
    a.anneal = anneal(a.grid, means, start_assignment, std::vector<double>(m, o.base_thickness_mm), o.optics, o.anneal);
    a.kernel_of_cell = a.anneal.kernel_of_cell;
    a.timings.anneal_s = since(t);

    // 3. Heights and re-aiming.
    t = Clock::now();
    report("heights", 0.0);
    a.heights = optimiseHeights(a.grid, means, a.kernel_of_cell, o.optics, o.base_thickness_mm, o.height_rounds);
    a.timings.heights_s = since(t);

    // 4. One micropatch per cell, from the cell's position and height, offset
    // so that its mean thickness is the proxy's (the proxy plane's mean over
    // the cell is its centre value).
    t = Clock::now();
    Surface& s = a.surface;
    s.nx = a.grid.cols * facets;
    s.ny = a.grid.rows * facets;
    s.pixel_mm = o.pixel_mm;
    s.origin_mm = a.grid.origin_mm;
    s.thickness_mm.assign(static_cast<std::size_t>(s.nx) * s.ny, 0.0f);
    s.ior = o.optics.ior;
    s.distance_mm = o.optics.distance_mm;
    s.reflective = o.optics.reflective;
    s.base_thickness_mm = o.base_thickness_mm;

    const MicropatchOptions po = micropatchOptions(o);
    const GradientIntegrator integrator(facets, facets);
    std::atomic<int> done{0};
    std::atomic<bool> failed{false};  // read by every thread; `failure` is written once, under the lock
    std::exception_ptr failure;
    double max_residual = 0.0;
    report("patches", 0.0);
#pragma omp parallel for schedule(dynamic, 1) reduction(max : max_residual)
    for (int c = 0; c < m; ++c) {
        if (failed.load(std::memory_order_relaxed)) continue;
        try {
            MicropatchOptions cell = po;
            const Eigen::Vector2d g = a.heights.gradients[c];
            const double tc = a.heights.thickness_mm[c];
            // Design from the glass the proxy leaves at the patch's lowest corner.
            cell.base_thickness_mm = std::max(0.0, tc - 0.5 * o.patch_mm * (std::abs(g.x()) + std::abs(g.y())));
            const Micropatch patch =
                designMicropatch(mixture.gaussians[a.kernel_of_cell[c]], centres[c], cell, &integrator);
            max_residual = std::max(max_residual, patch.residual_rms);
            double mean = 0.0;
            for (float v : patch.surface.thickness_mm) mean += v;
            mean /= patch.surface.thickness_mm.size();
            const double shift = tc - mean;
            const int i0 = (c % a.grid.cols) * facets, j0 = (c / a.grid.cols) * facets;
            for (int j = 0; j < facets; ++j)
                for (int i = 0; i < facets; ++i)
                    s.at(i0 + i, j0 + j) = static_cast<float>(patch.surface.at(i, j) + shift);
        } catch (...) {
#pragma omp critical(assembly_failure)
            if (!failure) failure = std::current_exception();
            failed = true;
        }
        const int finished = ++done;
        if (progress && omp_get_thread_num() == 0) report("patches", static_cast<double>(finished) / m);
    }
    if (failure) std::rethrow_exception(failure);
    report("patches", 1.0);
    a.max_patch_residual = max_residual;
    a.timings.patches_s = since(t);

    // 5. Level the patches against each other (their offsets only), or, in
    // the global mode, one least-squares solve over the whole lens.
    t = Clock::now();
    if (o.mode == AssemblyMode::patches && o.level_patches) {
        std::tie(a.border_step_before_mm, a.border_step_mm) = levelPatches(s, a.grid, facets);
    } else if (o.mode == AssemblyMode::global) {
        report("integrate", 0.0);
        std::vector<double> gx, gy, h;
        patchSlopes(s, facets, gx, gy);
        const GradientIntegrator whole(s.nx, s.ny);
        a.global_residual = whole.integrate(gx, gy, s.pixel_mm, h);
        for (std::size_t k = 0; k < h.size(); ++k) s.thickness_mm[k] = static_cast<float>(h[k]);
        report("integrate", 1.0);
    }
    // The thinnest point keeps the base thickness.
    const float lowest = *std::min_element(s.thickness_mm.begin(), s.thickness_mm.end());
    const float lift = static_cast<float>(o.base_thickness_mm) - lowest;
    for (float& v : s.thickness_mm) v += lift;
    a.timings.integrate_s = since(t);

    surfaceStats(a);
    a.timings.total_s = since(start);
    return a;
}

}  // namespace caustic
