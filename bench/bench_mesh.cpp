// Time to mesh and write the paper-size lens, printed as a Markdown row for
// bench/RESULTS.md (one configuration per run, so the peak memory is its own).
//
//   bench_mesh [--grid-mm G] [--format stl|obj|ply] [--ascii] [--header]
//
// The surface is 4480 x 4480 samples at 0.02 mm (89.6 mm square, 80 MB of
// floats), a smooth synthetic field: three incommensurate sine products of
// wavelength 3-8 mm (as bench_tracer's) plus a 2.8 mm micropatch-scale term,
// slopes up to about 0.25, 3 mm thick. It is meshed at G (0.1 mm by default)
// and written to a temporary directory, which is removed afterwards.
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "caustic/core/io/mesh_export.h"

using namespace caustic;

namespace {

double peakMb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024.0;
}

double since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Surface paperSizeField() {
    const int n = 4480;
    Surface s = makeSlab(n, n, 0.02, 0.0);
    const double k1 = 2 * M_PI / 5.3, k2 = 2 * M_PI / 3.1, k3 = 2 * M_PI / 7.7, k4 = 2 * M_PI / 2.8;
    const double a1 = 0.05 / k1, a2 = 0.05 / k2, a3 = 0.05 / k3, a4 = 0.1 / k4;
#pragma omp parallel for schedule(static)
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d p = s.sampleMm(i, j);
            const double t = 3.0 + a1 * std::sin(k1 * p.x()) * std::sin(k1 * p.y()) +
                             a2 * std::sin(k2 * p.x() + 0.7) * std::cos(k2 * 1.3 * p.y()) +
                             a3 * std::cos(k3 * 0.8 * p.x() + 0.2 * p.y()) +
                             a4 * std::sin(k4 * p.x()) * std::sin(k4 * p.y());
            s.at(i, j) = static_cast<float>(t);
        }
    s.base_thickness_mm = 3.0 - a1 - a2 - a3 - a4;
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    MeshOptions o;
    bool header = false;
    for (int k = 1; k < argc; ++k) {
        if (!std::strcmp(argv[k], "--grid-mm") && k + 1 < argc)
            o.grid_mm = std::stod(argv[++k]);
        else if (!std::strcmp(argv[k], "--format") && k + 1 < argc)
            o.format = parseMeshFormat(argv[++k]);
        else if (!std::strcmp(argv[k], "--ascii"))
            o.binary = false;
        else if (!std::strcmp(argv[k], "--header"))
            header = true;
        else {
            std::fprintf(stderr, "usage: bench_mesh [--grid-mm G] [--format stl|obj|ply] [--ascii] [--header]\n");
            return 2;
        }
    }
    const MeshFormat format = o.format.value_or(MeshFormat::Stl);
    const Surface s = paperSizeField();
    const double surface_mb = peakMb();

    const auto dir = std::filesystem::temp_directory_path() / ("bench-mesh-" + std::to_string(::getpid()));
    const auto path = dir / ("lens." + toString(format));
    auto t0 = std::chrono::steady_clock::now();
    const SurfaceMesh sm = meshSurface(s, o);
    const double mesh_s = since(t0);
    t0 = std::chrono::steady_clock::now();
    writeMesh(path, sm.mesh, format, o.binary);
    const double write_s = since(t0);
    const double file_mb = static_cast<double>(std::filesystem::file_size(path)) / (1024.0 * 1024.0);
    std::filesystem::remove_all(dir);
    const MeshReport& r = sm.report;

    if (header) {
        std::printf(
            "| grid mm | format | cells | triangles | vertices | mesh + deviation s | write s | total s | file MB | "
            "max deviation um | rms um | volume error | peak MB (surface alone) |\n");
        std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    }
    double integral = 0.0;  // of the samples' interpolant's cell averages: the midpoint rule, for reference
    for (float t : s.thickness_mm) integral += t;
    integral *= s.pixel_mm * s.pixel_mm;
    std::printf(
        "| %.3g | %s%s | %d x %d | %lld | %lld | %.2f | %.2f | %.2f | %.1f | %.2f | %.2f | %.1e | %.0f (%.0f) |\n",
        o.grid_mm, toString(format).c_str(), format == MeshFormat::Obj ? "" : (o.binary ? " binary" : " text"),
        r.grid_nx, r.grid_ny, static_cast<long long>(r.triangles), static_cast<long long>(r.vertices), mesh_s, write_s,
        mesh_s + write_s, file_mb, 1e3 * r.max_deviation_mm, 1e3 * r.rms_deviation_mm,
        (r.volume_mm3 - integral) / integral, peakMb(), surface_mb);
    return 0;
}
