#pragma once
// The whole flow of docs/architecture.md on one picture (`caustic run`), stage by stage,
// each stage's files written into a directory as it ends:
//   design     design/      (pipeline/design.h's files)
//   plan       plan/        (pipeline/plan_files.h)
//   post       job.rml, job.nc (+ their .json sidecars); with a roughing tool
//              ([mill] rough_tool) a job of one program per tool in each language:
//              job.1.rml, job.2.rml, job.job.json and gcode/job.1.nc, gcode/job.2.nc,
//              gcode/job.job.json (postproc/job_io.h)
//   estimate   estimate-rml.json, estimate-gcode.json (a job's: each program, the change, the sum)
//   dry-run    milled.pfm (+ .json): the RML-1 program on the simulated mill (a job's
//              programs in order on one stock, each with its own tool)
//   as milled  milled-surface.pfm (+ .json): the face the programs cut, in the
//              optics frame: the finishing cone swept exactly along what the
//              simulated mill executed ([dry_run] face_pixel_mm, the machine
//              file's mechanical Z step; pipeline::sweptOpticsFace), and its
//              caustic report/milled-caustic.png
//   wave       report/wave-CELL-designed.png, -milled.png: a sample of patches
//              ([simulate] wave_patches) by wave optics, designed and as milled,
//              each patch's face swept at wave_face_pixel_mm with the machine
//              file's mechanical Z step (the grating rays cannot see)
//   source     report/source-caustic.png, source-milled-caustic.png: the designed
//              and as-milled walls again under the job's light source ([light]
//              source_deg: the sun's 0.53 deg by default)
//   focus      report/focus-0.8.png ... focus-1.2.png: the ideal lens's caustic
//              at 0.8 ... 1.2 x D (the paper's Figure 13)
//   report     the page's pictures in report/ (and stock.toml for a thicker block);
//              the page itself (pipeline/run_report.h) is in the outcome
//
// A lens thicker than the job's stock is milled from a thicker block of the
// same footprint (the next standard PMMA thickness that holds it: 10, 12, 15,
// 20, 25, 30, 40 mm), with a warning; the paper's camera lens (14.6 mm of
// relief on 3 mm of base) needs the 20 mm block.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "caustic/core/io/mesh_export.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/simulation/metrics.h"
#include "caustic/core/simulation/patch_wave_check.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/pipeline/config/job_config.h"
#include "caustic/pipeline/design.h"
#include "caustic/pipeline/dry_run.h"
#include "caustic/pipeline/mill.h"
#include "caustic/pipeline/progress.h"
#include "caustic/pipeline/step_clock.h"
#include "caustic/planner/cutter.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"

namespace caustic::pipeline {

// Everything a run reads, checked before any work.
struct RunJob {
    std::filesystem::path image;
    std::optional<std::filesystem::path> job_file;  // empty: the built-in defaults (configs/jobs/paper.toml)
    DesignJob design;
    planner::Machine machine;
    planner::Tool tool;                       // with the job's stepovers
    planner::Stock stock;                     // the job's block
    std::optional<planner::Tool> rough_tool;  // [mill] rough_tool: roughs first (a job of two programs)
};

// Reads the job file and the machine, tool and stock files it names, and
// checks them and the picture. Throws InputError for anything wrong.
RunJob loadRunJob(const std::filesystem::path& image, const std::optional<std::filesystem::path>& job_file);

// A relief shallower than this many machine steps is "too flat to mill": the
// mill's z quantisation is then a large part of the optics (the paper gave up
// on Finckh et al.'s 0.07 mm lens for that reason).
constexpr double kTooFlatSteps = 10.0;

// The standard PMMA block thickness (mm) that holds a lens `thickness_mm` thick.
// Throws InputError above the thickest (40 mm).
double standardStockThicknessMm(double thickness_mm);

// The ideal lens's caustic with the wall at `factor` x D.
struct FocusPoint {
    double factor = 1.0;
    double distance_mm = 0.0;
    ImageComparison vs_target{};
    std::string picture;  // report/focus-F.png
};

// The designed and the as-milled walls under a light source `source_deg`
// across: the collimated traces' photons (same options, same seed), each
// turned over the source's disc.
struct SourceWalls {
    double source_deg = 0.0;
    Image designed, milled;  // irradiance on the target's wall grid
    ImageComparison designed_vs_target{}, milled_vs_target{};
};

SourceWalls traceUnderSource(const Surface& designed, const Surface& milled, const TraceOptions& collimated,
                             double source_deg, const Image& target, const Progress& progress = {});

// "in sunlight (0.53°)" for the sun, else "under the job's light, X°".
std::string sourceLabel(double source_deg);

// How the report names the wave check's second as-milled face: the same cut
// with a continuous Z (the figure if the machine's Z is finer than its file says).
inline constexpr const char* kContinuousZLabel = "with a continuous Z";

// How the traced as-milled face was made.
struct AsMilledFace {
    // true: swept exactly (sweptOpticsFace); false: the dry run's stock back in
    // the optics frame (a finishing tool that is not a cone, which the sweep's
    // closed forms do not know)
    bool swept = false;
    double pixel_mm = 0.0;  // its Z is continuous (run.cpp's sweptFaceOf says why)
    planner::SweptFaceStats stats;
    double seconds = 0.0;  // the sweep's wall time
};

struct RunOutcome {
    RunJob job;
    DesignOutcome design;
    MeshReport mesh;                                        // of design/surface.<format>
    double thickness_min_mm = 0.0, thickness_max_mm = 0.0;  // of the designed glass
    planner::Stock stock;                                   // the block it is milled from: the job's, or a thicker one
    bool stock_thickened = false;
    MillOutcome mill;
    std::vector<DryRunOutcome> dry_run;  // of job.rml, or of each program of the RML-1 job in order
    Surface milled;                      // the as-milled face in the optics frame, as traced
    AsMilledFace milled_face;            // how it was made
    ImageComparison milled_vs_target{};  // its caustic against the target
    ImageComparison milled_vs_ideal{};   // and against the designed surface's caustic
    std::optional<PatchWaveCheck> wave;  // the patches by wave optics (none: wave_patches = 0 or no sweep)
    SourceWalls under_source;            // the designed and as-milled walls under the job's light source
    std::vector<FocusPoint> focus;
    planner::Box3 tip_table_mm;  // where the tip goes (park and every move's end), table frame
    std::vector<std::string> warnings;
    std::vector<StepTime> steps;  // up to the report
    double seconds = 0.0;         // up to the report
    std::string html;             // index.html
};

// The steps runJob times on its clock.
constexpr int kRunSteps = 10;

// Runs the stages into `dir` (which must exist, empty; a staging directory),
// timing each on `clock` (design, plan, post, estimate, dry-run, simulate as
// milled, wave optics, simulate under the source, focus strip, report). Throws InputError for what the stages reject.
RunOutcome runJob(const RunJob& job, const std::filesystem::path& dir, StepClock& clock,
                  const ProgressSink& progress = {});

// run.json's figures.
nlohmann::json runJson(const RunOutcome& outcome);

}  // namespace caustic::pipeline
