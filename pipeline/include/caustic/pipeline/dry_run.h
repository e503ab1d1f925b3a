#pragma once
// The dry run: a program streamed to the simulated mill over the machine's
// link (the Roland simulator for RML-1, grbl for G-code), and the stock after
// what it executed (machine frame, top face z = 0, from the stock's lower-left
// corner).

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "caustic/core/lens/surface.h"
#include "caustic/pipeline/progress.h"
#include "caustic/planner/cutter.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/heightmap.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/swept_face.h"
#include "caustic/postproc/canonical_move.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::pipeline {

struct DryRunOutcome {
    planner::Heightmap milled;                   // `pixel_mm` pitch, machine frame
    std::vector<postproc::CanonicalMove> moves;  // what the simulated mill executed
    double pixel_mm = 0.0;
    planner::Stock stock;
    std::string tool;  // the tool's name
    postproc::Language language = postproc::Language::Rml1;
    std::size_t commands = 0;       // of the program
    double simulated_time_s = 0.0;  // link and machine, as streamed
    double machine_time_s = 0.0;    // the machine's motion alone
    double removed_mm3 = 0.0;
    std::size_t overflow_bytes = 0;  // bytes the device's buffer could not take (0: the flow control held)
    std::size_t peak_buffer_bytes = 0;
};

// Throws InputError for a pitch <= 0 or one that makes too many pixels, and
// machine::JobError when the simulated mill stops the job.
// `from`: the stock as an earlier program of the job left it (its grid: `pixel_mm`
// over the stock); null: the uncut stock. removed_mm3 is what this program removed.
DryRunOutcome dryRun(const postproc::ParsedProgram& program, const planner::Machine& machine, const planner::Tool& tool,
                     const planner::Stock& stock, double pixel_mm, const ProgressSink& progress = {},
                     const planner::Heightmap* from = nullptr);

// A job's programs in order on one stock, `tools[k]` cutting `programs[k]`: each
// program starts from the stock the one before left (the first from the uncut stock).
std::vector<DryRunOutcome> dryRunJob(const std::vector<const postproc::ParsedProgram*>& programs,
                                     const planner::Machine& machine, const std::vector<planner::Tool>& tools,
                                     const planner::Stock& stock, double pixel_mm, const ProgressSink& progress = {});

// A job's figures in all: the sums over its programs (the tool changes are the operator's, not timed).
struct DryRunTotals {
    std::size_t commands = 0, moves = 0;
    double simulated_time_s = 0.0, machine_time_s = 0.0, removed_mm3 = 0.0;
};
DryRunTotals dryRunTotals(const std::vector<DryRunOutcome>& runs);

// The as-milled face in the optics frame (planner::opticsFaceShell: `design`'s
// optics) on `grid`'s nodes (planner::latticeFaceGrid: the machine's lattice
// over the part's footprint, or a window of it): the cone `tool` swept exactly along
// `moves` (planner/swept_face.h says what that assumes), tile by tile; where
// `floor` (an earlier program's dry-run stock, machine frame: a roughing end
// mill the sweep's closed forms do not know) is lower at a node's pixel, that.
// Throws InputError for a tool that is not a cone (swept_face.h).
struct OpticsFace {
    Surface face;
    planner::SweptFaceStats stats;
    double seconds = 0.0;  // wall time of the sweep
};
OpticsFace sweptOpticsFace(const std::vector<postproc::CanonicalMove>& moves, const planner::Tool& tool,
                           const planner::PartPlacement& placement, const Surface& design,
                           const planner::NodeGrid& grid, const planner::SweptFaceOptions& options,
                           const planner::Heightmap* floor = nullptr, const ProgressSink& progress = {});

// milled.json's figures (without "program", which the caller names).
nlohmann::json dryRunJson(const DryRunOutcome& outcome);
// The same for a job (without "program"): the last program's stock, the totals, the
// tools in order, the number of tool changes, and each program's own figures named `files[k]`.
nlohmann::json dryRunJobJson(const std::vector<DryRunOutcome>& runs, const std::vector<std::string>& files);

}  // namespace caustic::pipeline
