#pragma once
// The milling stages: a plan's toolpaths posted as a machine program (RML-1 or
// G-code), read back as the machine would read it and timed pass by pass; and
// what a run mills (the plan and both programs).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "caustic/planner/machine.h"
#include "caustic/planner/plan.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"
#include "caustic/postproc/job_io.h"
#include "caustic/postproc/program.h"
#include "caustic/postproc/program_estimate.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::pipeline {

// How a toolpath becomes a program (`caustic post`'s flags; postproc/post_options.h).
struct PostOptions {
    double merge_tolerance_mm = 0.0;  // one-sided merge of collinear cut points (mm)
    double xy_slope_bound = 1.0;      // |grad z_tip| bound for the XY-rounding lift
    double spinup_s = 2.0;            // dwell after the spindle starts (s)
    bool compact = false;             // RML-1: no newline after each ';'
};

struct PostedProgram {
    postproc::Program program;       // with its passes' estimates filled in
    postproc::ParsedProgram parsed;  // the program as read back
    postproc::ProgramEstimate estimate;
};

// The program of a toolpath in `language`, inside the envelope of `machine`
// with `stock` on its table. Throws InputError for a coordinate outside the
// envelope or the language's range.
PostedProgram post(const planner::Toolpath& toolpath, const planner::Machine& machine, const planner::Stock& stock,
                   postproc::Language language, const PostOptions& options = {});

// Writes the program and its sidecar (postproc/program_io.h) and logs what they hold.
void writePostedProgram(const std::filesystem::path& path, const PostedProgram& posted);

// A toolpath that changes tools, posted as one program per tool (planner::toolRuns),
// each a complete program of its own (spindle on before it cuts, ends raised with the
// spindle off, parked) checked as `post` checks one; `output` names them
// (postproc/job_io.h: job.rml -> job.1.rml, job.2.rml, job.job.json). The operator
// sets every tool's Z origin at `touch_off_mm`.
struct PostedJob {
    std::vector<PostedProgram> programs;
    postproc::Job job;
};
PostedJob postJob(const planner::Toolpath& toolpath, const planner::Machine& machine, const planner::Stock& stock,
                  postproc::Language language, const planner::Point3& touch_off_mm, const std::filesystem::path& output,
                  const PostOptions& options = {});

// Writes the programs (and their sidecars), then the job sidecar last.
void writePostedJob(const std::filesystem::path& output, const PostedJob& job);

// `caustic estimate --json`'s figures: per pass and in total, with the link's capacity.
nlohmann::json estimateJson(const std::filesystem::path& program, postproc::Language language,
                            const postproc::ParsedProgram& parsed, const postproc::ProgramEstimate& estimate);

// `caustic estimate --json`'s figures of a job (postproc/job_io.h) named `job_file`:
// `programs[k]` (estimateJson's, in order) with its tool, the tool changes as the
// operator's steps (not timed), and the sums.
nlohmann::json jobEstimateJson(const std::string& job_file, const postproc::Job& job,
                               std::vector<nlohmann::json> programs);

// What a run mills: the plan, and its programs in both languages: one each (job.rml,
// job.nc), or with a roughing tool one per tool each, a job (job.1.rml, job.2.rml and
// job.job.json; gcode/job.1.nc, gcode/job.2.nc and gcode/job.job.json).
struct MillOutcome {
    planner::PlanOptions plan_options;
    planner::Plan plan;
    PostedJob rml, gcode;                             // the programs in order (job: filled for a job only)
    std::vector<std::string> rml_files, gcode_files;  // each program's file in the run's directory
    std::string rml_job_file, gcode_job_file;         // the job sidecar's; empty for one program
    // The lattice fine pass's band measured on each language's program as read back (the
    // post's self-check, postproc/band_check.h); empty without a lattice fine pass.
    std::optional<planner::BandMeasure> rml_band, gcode_band;
};

// What the lattice fine pass's band is measured against (the post's self-check,
// postproc/band_check.h): the compensated tip path the pass was planned on, its path
// between samples, the raster axis and the band. Views: the owner outlives it.
struct BandReference {
    const planner::Heightmap* compensated = nullptr;
    const std::vector<planner::PathBetween>* between = nullptr;
    char axis = 'x';
    planner::Band band;
};

// A plan's reference: its compensated path, the path between samples, the fine pass's
// axis and `options`' band (empty when the plan has no lattice fine pass).
std::optional<BandReference> planBandReference(const planner::Plan& plan, const planner::PlanOptions& options);

// The band of the pass named "fine" in `program` measured on the program as read back;
// empty when it holds no fine pass.
std::optional<planner::BandMeasure> fineBand(const PostedProgram& program, const BandReference& reference);

// fineBand, also recorded in the program's fine pass (postproc::ProgramPass::band: its
// sidecar carries it).
std::optional<planner::BandMeasure> recordFineBand(PostedProgram& program, const BandReference& reference);

// The band of the plan's lattice fine pass measured on the posted programs read back (the
// program holding it: the last); empty when the plan has no lattice fine pass.
std::optional<planner::BandMeasure> programBand(const planner::Plan& plan, const planner::PlanOptions& options,
                                                const PostedJob& posted);

}  // namespace caustic::pipeline
