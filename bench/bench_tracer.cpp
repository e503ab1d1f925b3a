// Timed runs of the photon tracer, printed as Markdown for bench/RESULTS.md.
//
//   bench_tracer [--quick] [--runs K] [--normals smooth|bilinear|both]
//
// The surface is the paper's lens size: 4480 x 4480 samples at 0.02 mm (89.6 mm
// square, 80 MB of floats), either a slab or a smooth bumpy field with slopes
// of about 0.1 (a sum of incommensurate sine products, like a field of
// micropatches). The wall is the footprint at 0.1 mm (896 x 896 pixels), 250 mm
// away. Each row is the median of K runs in this process (the first run, which
// also pages the surface in, is not counted), for each way of interpolating the
// surface (TraceOptions::normals; both by default).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "caustic/core/simulation/photon_tracer.h"

using namespace caustic;

namespace {

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

Surface bumpy(int n, double pixel_mm) {
    Surface s = makeSlab(n, n, pixel_mm, 0.0);
    // Three terms of wavelength ~3-7 mm; each contributes a slope amplitude of
    // 2 pi a / lambda, about 0.05, so the steepest points are near 0.15.
    const double k1 = 2 * M_PI / 5.3, k2 = 2 * M_PI / 3.1, k3 = 2 * M_PI / 7.7;
    const double a1 = 0.05 / k1, a2 = 0.05 / k2, a3 = 0.05 / k3;
#pragma omp parallel for schedule(static)
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d p = s.sampleMm(i, j);
            const double t = 3.0 + a1 * std::sin(k1 * p.x()) * std::sin(k1 * p.y()) +
                             a2 * std::sin(k2 * p.x() + 0.7) * std::cos(k2 * 1.3 * p.y()) +
                             a3 * std::cos(k3 * 0.8 * p.x() + 0.2 * p.y());
            s.at(i, j) = static_cast<float>(t);
        }
    s.base_thickness_mm = 3.0 - a1 - a2 - a3;
    return s;
}

struct Row {
    const char* name;
    const Surface* surface;
    bool point;
    bool fresnel;
    std::int64_t photons;
};

}  // namespace

int main(int argc, char** argv) {
    bool quick = false;
    int runs = 5;
    std::vector<SurfaceNormals> modes = {SurfaceNormals::smooth, SurfaceNormals::bilinear};
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) {
            quick = true;
        } else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) {
            runs = std::max(1, std::atoi(argv[++i]));
        } else if (!std::strcmp(argv[i], "--normals") && i + 1 < argc &&
                   (!std::strcmp(argv[i + 1], "both") || !std::strcmp(argv[i + 1], "smooth") ||
                    !std::strcmp(argv[i + 1], "bilinear"))) {
            const std::string m = argv[++i];
            if (m != "both") modes = {parseSurfaceNormals(m)};
        } else {
            std::fprintf(stderr, "usage: bench_tracer [--quick] [--runs K] [--normals smooth|bilinear|both]\n");
            return 2;
        }
    }
    if (quick) runs = std::min(runs, 3);
    const int n = 4480;
    const double pixel = 0.02;
    const Surface slab = makeSlab(n, n, pixel, 3.0);
    const Surface bump = bumpy(n, pixel);
    Surface mirror = bump;
    mirror.reflective = true;
    double steepest = 0.0;
    for (int j = 0; j + 1 < n; j += 7)
        for (int i = 0; i + 1 < n; ++i)
            steepest = std::max(
                steepest, std::hypot(bump.at(i + 1, j) - bump.at(i, j), bump.at(i, j + 1) - bump.at(i, j)) / pixel);
    const std::int64_t big = quick ? 20'000'000 : 100'000'000, small = quick ? 4'000'000 : 20'000'000;

    std::printf(
        "surface %d x %d at %.2f mm (%.1f mm square), bumpy one's steepest slope %.3f; wall %d x %d at 0.1 mm, "
        "250 mm away; %d threads; median of %d runs\n\n",
        n, n, pixel, n * pixel, steepest, 896, 896, omp_get_max_threads(), runs);
    std::printf(
        "| light | surface | normals | Fresnel | photons | s (median) | Mphotons/s (median) | min / max Mphotons/s | "
        "on / off / TIR / lost %% |\n|---|---|---|---|---|---|---|---|---|\n");
    const char* point = "point, 1 m above the centre";
    const std::vector<Row> rows = {
        {"collimated", &bump, false, false, big}, {"collimated", &slab, false, false, big},
        {"collimated", &bump, false, true, big},  {"collimated", &mirror, false, false, big},
        {point, &bump, true, false, small},       {point, &slab, true, false, small},
        {point, &mirror, true, false, small},
    };
    for (const Row& r : rows) {
        for (const SurfaceNormals mode : modes) {
            TraceOptions o;
            o.normals = mode;
            o.photons = r.photons;
            o.point_light = r.point;
            o.fresnel = r.fresnel;
            o.light_mm = Eigen::Vector3d(0.5 * n * pixel, 0.5 * n * pixel, 1000.0);
            o.wall.pixel_mm = 0.1;
            std::vector<double> rate, secs;
            TraceResult last;
            for (int k = 0; k <= runs; ++k) {
                last = tracePhotons(*r.surface, o);
                if (k == 0) continue;  // warm-up: pages in the surface, sizes the allocator
                rate.push_back(last.photons_per_second);
                secs.push_back(last.seconds);
            }
            const PhotonAccounting& a = last.accounting;
            const double t = 100.0 / a.traced;
            std::printf(
                "| %s | %s | %s | %s | %lld | %.3f | **%.1f** | %.1f / %.1f | %.2f / %.2f / %.3f / %.3f |\n", r.name,
                r.surface == &slab     ? "slab"
                : r.surface == &mirror ? "bumpy mirror"
                                       : "bumpy lens",
                toString(mode), r.fresnel ? "yes" : "no", (long long)a.traced, median(secs), median(rate) / 1e6,
                *std::min_element(rate.begin(), rate.end()) / 1e6, *std::max_element(rate.begin(), rate.end()) / 1e6,
                a.on_image * t, a.off_image * t, a.total_internal_reflection * t, a.lost * t);
            std::fflush(stdout);
        }
    }
    return 0;
}
