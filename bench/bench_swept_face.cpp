// The as-milled face of a whole lens at the fine pass's resolution, exact along
// every executed move (planner/swept_face.h), from a `caustic run` directory:
//   bench_swept_face RUNDIR [pixel_mm = 0.01] [mechanical_step_mm = 0.0025] [tile_px = 128]
// reads RUNDIR/job.rml (its moves, as the simulated mill's reader parses them),
// RUNDIR/plan/plan.json (the placement) and RUNDIR/design/surface.pfm (the
// optics), writes RUNDIR/milled-face.pfm (an optics-frame Surface for
// `caustic simulate`) and prints a Markdown row: nodes, tiles, moves, time, peak memory.

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "caustic/core/lens/surface.h"
#include "caustic/machine/device.h"
#include "caustic/planner/frame.h"
#include "caustic/postproc/program_reader.h"

using namespace caustic;

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: bench_swept_face RUNDIR [pixel_mm] [mechanical_step_mm] [tile_px]\n");
        return 2;
    }
    const std::filesystem::path dir = argv[1];
    const double pixel = argc > 2 ? std::stod(argv[2]) : 0.01;
    planner::SweptFaceOptions o;
    o.mechanical_step_mm = argc > 3 ? std::stod(argv[3]) : 0.0025;
    o.tile_px = argc > 4 ? std::stoi(argv[4]) : 128;
    std::ifstream pj(dir / "plan" / "plan.json");
    const nlohmann::json plan = nlohmann::json::parse(pj);
    planner::PartPlacement pl;
    pl.machine_x0_mm = plan["placement"]["machine_x0_mm"];
    pl.machine_y0_mm = plan["placement"]["machine_y0_mm"];
    pl.floor_z_mm = plan["placement"]["floor_z_mm"];
    pl.width_mm = plan["placement"]["width_mm"];
    pl.height_mm = plan["placement"]["height_mm"];
    const Surface design = readSurface(dir / "design" / "surface.pfm");
    pl.optics_origin_mm = design.origin_mm;
    const auto t0 = std::chrono::steady_clock::now();
    const postproc::ParsedProgram program = postproc::readProgramFile(dir / "job.rml", postproc::Language::Rml1);
    const auto t1 = std::chrono::steady_clock::now();
    const planner::NodeGrid grid = planner::latticeFaceGrid(pl, pixel);
    Surface face = planner::opticsFaceShell(grid, pl, design);
    const planner::SweptFaceStats st = machine::milledFace(
        program.moves, planner::Tool{}, grid, o,
        [&](int i0, int j0, int w, int h, const double* z) { planner::setFaceTile(face, pl, i0, j0, w, h, z); });
    const auto t2 = std::chrono::steady_clock::now();
    writeSurface(dir / "milled-face.pfm", face);
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    const double parse_s = std::chrono::duration<double>(t1 - t0).count(),
                 face_s = std::chrono::duration<double>(t2 - t1).count();
    std::printf(
        "| %d x %d nodes at %.4f mm | %ld tiles of %d | %zu moves (%zu below the top) | %.3g evaluations | "
        "parse %.1f s | face %.1f s | peak %.0f MB |\n",
        grid.nx, grid.ny, pixel, st.tiles, st.tile_px, program.moves.size(), st.segments, st.evaluations, parse_s,
        face_s, u.ru_maxrss / 1024.0);
    return 0;
}
