// Planning the paper's lens: the fine pass of an 89.6 mm surface (4480 x 4480
// samples at 0.02 mm) with the C2-171-010K on the EGX-600, printed as Markdown
// for bench/RESULTS.md.
//
//   bench_planner [--quick] [--tile N] [--threads T] [--no-draft]
//
// The surface is synthetic, with the structure of an assembled lens: 32 x 32
// cells of 2.8 mm, each a tilted, curved micropatch-like facet (slopes up to
// about 0.3, curvature radius down to ~10 mm) with its own height, on a slow
// global bump; thickness 2.5-8 mm in a 10 mm PMMA block (so the draft takes
// up to 7.5 mm in layers). Timed: the exact compensation over the whole
// surface, the fine raster with one-sided simplification, and, on a tile of N x N
// samples in the same run, the brute-force compensation, compared value for
// value with the fast one; the speed-up is the ratio of the per-sample times.
// Then the time estimate of the draft and fine passes with the default feeds.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "caustic/planner/compensate.h"
#include "caustic/planner/estimate.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/raster.h"

using namespace caustic;
using namespace caustic::planner;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

Surface paperLikeLens(int n, double pixel) {
    Surface s = makeSlab(n, n, pixel, 0.0);
    const double cell = 2.8;
    const int cells = static_cast<int>(std::ceil(n * pixel / cell));
    std::mt19937 rng(2011);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    struct Facet {
        double h, ax, ay, c;
    };
    std::vector<Facet> f(static_cast<std::size_t>(cells) * cells);
    for (Facet& x : f) x = {0.6 * u(rng), 0.3 * u(rng), 0.3 * u(rng), 0.05 * u(rng)};
    const double W = n * pixel;
#pragma omp parallel for schedule(static)
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double x = (i + 0.5) * pixel, y = (j + 0.5) * pixel;
            const int ci = std::min(cells - 1, static_cast<int>(x / cell)),
                      cj = std::min(cells - 1, static_cast<int>(y / cell));
            const Facet& p = f[static_cast<std::size_t>(cj) * cells + ci];
            const double lu = x - (ci + 0.5) * cell, lv = y - (cj + 0.5) * cell;
            const double global = 2.0 * std::sin(M_PI * x / W) * std::sin(M_PI * y / W);
            const double t = 4.5 + global + p.h + p.ax * lu + p.ay * lv + p.c * (lu * lu + lv * lv);
            s.at(i, j) = static_cast<float>(std::clamp(t, 2.5, 8.0));
        }
    s.base_thickness_mm = 2.5;
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    bool quick = false, draft = true;
    int tile = 48, threads = omp_get_max_threads();
    for (int k = 1; k < argc; ++k) {
        if (!std::strcmp(argv[k], "--quick"))
            quick = true;
        else if (!std::strcmp(argv[k], "--no-draft"))
            draft = false;
        else if (!std::strcmp(argv[k], "--tile") && k + 1 < argc)
            tile = std::atoi(argv[++k]);
        else if (!std::strcmp(argv[k], "--threads") && k + 1 < argc)
            threads = std::atoi(argv[++k]);
        else {
            std::fprintf(stderr, "usage: bench_planner [--quick] [--tile N] [--threads T] [--no-draft]\n");
            return 2;
        }
    }
    omp_set_num_threads(threads);
    const int n = quick ? 1120 : 4480;
    const double pixel = 0.02;
    const Machine machine;
    const Tool tool;  // C2-171-010K, 30 degrees (unverified)
    Stock stock;      // 100 x 100 x 10 mm PMMA
    const Surface s = paperLikeLens(n, pixel);
    const PartPlacement pl = placePart(s, stock);
    checkPlacement(s, pl, stock, machine, "synthetic lens");
    const Heightmap part = machineHeightmap(s, pl, 0);

    double t0 = now();
    const Footprint fp = makeFootprint(tool, pixel);
    const double t_footprint = now() - t0;
    t0 = now();
    const Heightmap comp = compensate(part, fp);
    const double t_comp = now() - t0;
    const double evaluated = lastCompensateOffsetsPerSample();
    RasterOptions ro;
    t0 = now();
    const ToolpathPass fine = planFinePass(comp, tool, machine, ro);
    const double t_fine = now() - t0;

    // Brute force on a tile at the centre, against the fast values.
    const int ti0 = n / 2 - tile / 2, tj0 = n / 2 - tile / 2;
    t0 = now();
    std::vector<double> brute(static_cast<std::size_t>(tile) * tile);
#pragma omp parallel for schedule(dynamic, 1)
    for (int j = 0; j < tile; ++j)
        for (int i = 0; i < tile; ++i) {
            double best = -std::numeric_limits<double>::infinity();
            for (std::size_t k = 0; k < fp.dx.size(); ++k) {
                const int a = ti0 + i + fp.dx[k], b = tj0 + j + fp.dy[k];
                if (a < 0 || b < 0 || a >= n || b >= n) continue;
                best = std::max(best, part.at(a, b) - fp.phi_mm[k]);
            }
            brute[static_cast<std::size_t>(j) * tile + i] = best;
        }
    const double t_brute = now() - t0;
    std::size_t mismatches = 0;
    for (int j = 0; j < tile; ++j)
        for (int i = 0; i < tile; ++i)
            mismatches += brute[static_cast<std::size_t>(j) * tile + i] != comp.at(ti0 + i, tj0 + j);
    const double per_fast = t_comp / (double(n) * n), per_brute = t_brute / (double(tile) * tile);

    std::printf("## Planner: `bench_planner%s`\n\n", quick ? " --quick" : "");
    std::printf(
        "Synthetic %d x %d lens at %.2f mm (%.1f mm square), %zu footprint offsets (shank radius %d px), %d "
        "threads.\n\n",
        n, n, pixel, n * pixel, fp.dx.size(), fp.radius_px, threads);
    std::printf("| step | seconds |\n|---|---|\n");
    std::printf("| footprint | %.3f |\n", t_footprint);
    std::printf("| exact compensation, whole surface (%.1f offsets evaluated per sample) | %.2f |\n", evaluated,
                t_comp);
    std::printf("| fine raster + one-sided simplification (%zu moves) | %.2f |\n", fine.moves.size(), t_fine);
    std::printf("| **fine pass planned** | **%.2f** |\n", t_comp + t_fine);
    std::printf("| brute force on a %d x %d tile (%zu mismatches against the fast values) | %.2f |\n", tile, tile,
                mismatches, t_brute);
    std::printf("\nPer sample: fast %.3g us, brute force %.3g us: **%.0fx** faster.\n\n", 1e6 * per_fast,
                1e6 * per_brute, per_brute / per_fast);

    Toolpath path;
    path.machine = machine.name;
    path.tool = tool.name;
    path.park_mm = {0, 0, machine.safe_z_mm};
    double t_draft = 0.0;
    if (draft) {
        t0 = now();
        path.passes.push_back(planDraftPass(comp, tool, machine, ro));
        t_draft = now() - t0;
    }
    path.passes.push_back(fine);
    t0 = now();
    const TimeEstimate e = estimateTime(path, machine);
    const double t_est = now() - t0;
    std::printf(
        "Draft planned in %.2f s, estimate in %.2f s. Feeds: %.1f mm/s cutting, %.1f mm/s plunging "
        "(configs/tools/c2-171-010k.toml), "
        "acceleration %.0f mm/s^2, junction deviation %.3f mm (unverified).\n\n",
        t_draft, t_est, tool.fine.feed_mm_s, tool.fine.plunge_feed_mm_s, machine.acceleration_mm_s2,
        machine.junction_deviation_mm);
    std::printf(
        "| pass | layers | moves | cut (m) | estimate (h) | link needed, mean / peak (B/s) | link-limited at 9600 baud "
        "(h) | paper (h) |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
    for (std::size_t k = 0; k < path.passes.size(); ++k) {
        const PassEstimate& p = e.passes[k];
        std::printf("| %s | %zu | %zu | %.1f | %.1f | %.0f / %.0f | %.1f | %s |\n", p.name.c_str(),
                    path.passes[k].layer_z_mm.size(), p.moves, p.cut_mm / 1000.0, p.time_s / 3600.0, p.link_bytes_s,
                    p.peak_link_bytes_s, p.link_limited_time_s / 3600.0, p.name == "draft" ? "12-24" : "24-48");
    }
    std::printf("| total | | | %.1f | %.1f | | %.1f | 36-72 |\n", e.cut_mm / 1000.0, e.time_s / 3600.0,
                e.link_limited_time_s / 3600.0);
    return mismatches == 0 ? 0 : 1;
}
