// Time to post the fine pass of the paper's lens, printed as Markdown.
//
//   bench_postproc [--every-point]
//
// The fine pass: a zig-zag raster along x over 89.6 x 89.6 mm at 0.02 mm
// spacing (4481 lines of 4481 points), on a synthetic compensated surface with
// the lens's scale of detail (32 x 32 patches of 2.8 mm, bumps of 0.1-0.3 mm on
// a 2 mm sag), its lines simplified one-sidedly by the planner's own
// simplifyOneSided at its default 0.005 mm, as `caustic plan` does; and the
// same raster unsimplified (every point, with --every-point), the worst case. Posted in RML-1 and
// G-code for the EGX-600; then the program is parsed back and estimated, so the
// link rate it needs at 9600 baud comes from the program's own bytes.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "caustic/planner/raster.h"
#include "caustic/postproc/gcode_writer.h"
#include "caustic/postproc/program_estimate.h"
#include "caustic/postproc/program_reader.h"
#include "caustic/postproc/rml1_writer.h"

using namespace caustic;

namespace {

double seconds(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The tip height of the synthetic compensated surface (mm, below the stock's top).
double tipZ(double x, double y) {
    const double kPi = 3.14159265358979323846, a = 2.8;
    const double cx = x - 44.8, cy = y - 44.8;
    const double sag = -0.5 - 2.0 * (cx * cx + cy * cy) / (2.0 * 44.8 * 44.8);
    const double bumps = 0.2 * std::sin(2 * kPi * x / a) * std::sin(2 * kPi * y / a) +
                         0.08 * std::sin(2 * kPi * (0.37 * x + 0.11 * y) / a + 0.4 * std::sin(y / 7.0));
    return sag + bumps;
}

planner::Toolpath finePass(bool simplify, std::size_t& points) {
    const int n = 4481;
    const double step = 0.02, x0 = 5.2, y0 = 5.2, safe = 5.0;
    planner::ToolpathPass p;
    p.name = "fine";
    p.stepover_mm = step;
    p.feed_mm_s = 5.0;
    p.plunge_feed_mm_s = 2.0;
    p.rapid_mm_s = 25.0;
    p.spindle_rpm = 20000.0;
    p.safe_z_mm = safe;
    using K = planner::MoveKind;
    std::vector<double> s(n), z(n);
    points = 0;
    for (int j = 0; j < n; ++j) {
        const double y = y0 + j * step;
        for (int k = 0; k < n; ++k) {
            const int i = (j % 2 == 0) ? k : n - 1 - k;
            s[k] = x0 + i * step;
            z[k] = tipZ(s[k], y);
        }
        points += n;
        if (j == 0) {
            p.moves.push_back({K::Rapid, {s[0], y, safe}});
            p.moves.push_back({K::Plunge, {s[0], y, z[0]}});
        } else {
            p.moves.push_back({K::Cut, {s[0], y, z[0]}});  // the zig-zag's step to the next line
        }
        if (simplify) {
            const planner::SimplifiedRun r = planner::simplifyOneSided(s, z, 0.005);
            for (std::size_t q = 1; q < r.index.size(); ++q) p.moves.push_back({K::Cut, {s[r.index[q]], y, r.z_mm[q]}});
        } else {
            for (int k = 1; k < n; ++k) p.moves.push_back({K::Cut, {s[k], y, z[k]}});
        }
    }
    p.moves.push_back({K::Rapid, {p.moves.back().to.x_mm, p.moves.back().to.y_mm, safe}});
    planner::Toolpath t;
    t.machine = "Roland EGX-600";
    t.tool = "C2-171-010K";
    t.park_mm = {0.0, 95.0, 20.0};
    t.passes.push_back(std::move(p));
    return t;
}

}  // namespace

int main(int argc, char** argv) {
    const bool every_point = argc > 1 && std::strcmp(argv[1], "--every-point") == 0;
    postproc::PostOptions o;
    o.envelope_mm = postproc::envelopeInWorkFrame(o.machine, planner::Stock{});
    std::printf(
        "| toolpath | language | moves in | post (s) | bytes | commands | merged | parse (s) | estimate (s) | "
        "fine pass time (h) | link needed, mean / peak (B/s) | at 9600 baud (h) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (bool simplify : {true, false}) {
        if (!simplify && !every_point) break;
        std::size_t points = 0;
        const auto tg = std::chrono::steady_clock::now();
        const planner::Toolpath t = finePass(simplify, points);
        const double gen_s = seconds(tg);
        std::fprintf(stderr, "%s toolpath: %zu moves from %zu points in %.2f s\n", simplify ? "simplified" : "raw",
                     t.passes[0].moves.size(), points, gen_s);
        for (postproc::Language lang : {postproc::Language::Rml1, postproc::Language::Gcode}) {
            const auto t0 = std::chrono::steady_clock::now();
            postproc::Program prog =
                lang == postproc::Language::Rml1 ? postproc::writeRml1(t, o) : postproc::writeGcode(t, o);
            const double post_s = seconds(t0);
            const auto t1 = std::chrono::steady_clock::now();
            postproc::ParsedProgram parsed = postproc::parseProgram(lang, prog.text);
            const double parse_s = seconds(t1);
            if (!parsed.errors.empty()) {
                std::fprintf(stderr, "parse error: %s\n", parsed.errors.front().describe().c_str());
                return 1;
            }
            parsed.program.passes = prog.passes;
            const auto t2 = std::chrono::steady_clock::now();
            const postproc::ProgramEstimate e = postproc::estimateProgram(parsed, o.machine);
            const double est_s = seconds(t2);
            const postproc::ProgramPassEstimate& f = e.passes[0];
            std::printf("| %s | %s | %zu | %.2f | %zu | %zu | %zu | %.2f | %.2f | %.1f | %.0f / %.0f | %.1f |\n",
                        simplify ? "simplified 0.005 mm" : "every point",
                        lang == postproc::Language::Rml1 ? "RML-1" : "G-code", t.passes[0].moves.size(), post_s,
                        prog.text.size(), prog.commands.size(), prog.quantisation.merged_points, parse_s, est_s,
                        f.time_s / 3600.0, f.link_bytes_s, f.peak_link_bytes_s, f.link_limited_time_s / 3600.0);
            std::fflush(stdout);
        }
    }
    return 0;
}
