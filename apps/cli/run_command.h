#pragma once
// `caustic run IMAGE -o OUTDIR [--job F]`: the whole flow of DESIGN.md on one
// picture, on the paper's defaults unless the job says otherwise:
//   design     OUTDIR/design/      (caustic design's files)
//   plan       OUTDIR/plan/        (caustic plan's files)
//   post       OUTDIR/job.rml, OUTDIR/job.nc (+ their .json sidecars)
//   estimate   OUTDIR/estimate-rml.json, OUTDIR/estimate-gcode.json
//   dry-run    OUTDIR/milled.pfm (+ .json): the RML-1 program on the simulated mill
//   as milled  OUTDIR/milled-surface.pfm (+ .json, .png): back in the optics frame, and
//              its caustic OUTDIR/report/milled-caustic.png
//   focus      OUTDIR/report/focus-0.8.png ... focus-1.2.png: the ideal lens's caustic
//              at 0.8 ... 1.2 x D (the paper's Figure 13)
//   report     OUTDIR/index.html and its pictures in OUTDIR/report/; OUTDIR/run.json
// Everything goes into a hidden staging directory beside OUTDIR, which is renamed
// into place at the end: a failed run leaves nothing behind, and OUTDIR (if it
// exists) must be empty or an earlier run's (it holds run.json), which is replaced.
//
// A lens thicker than the job's stock is milled from a thicker block of the
// same footprint (the next standard PMMA thickness that holds it: 10, 12, 15,
// 20, 25, 30, 40 mm), written as OUTDIR/stock.toml, with a warning in the
// report and on stderr; the paper's camera lens (14.6 mm of relief on 3 mm of
// base) needs the 20 mm block.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <optional>

namespace caustic::cli {

struct RunCommand {
    std::filesystem::path image;
    std::filesystem::path output_dir;
    std::optional<std::filesystem::path> job;  // default: the paper's setup (configs/jobs/paper.toml)
};

void addRunCommand(CLI::App& app, RunCommand& command, bool& selected);
void runRun(const RunCommand& command, bool show_progress);

// The standard PMMA block thickness (mm) that holds a lens `thickness_mm` thick.
// Throws InputError above the thickest (40 mm).
double standardStockThicknessMm(double thickness_mm);

}  // namespace caustic::cli
