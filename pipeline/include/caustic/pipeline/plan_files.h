#pragma once
// A plan directory (`caustic plan`'s output):
//   draft.ctp, fine.ctp   the passes, in that order (planner/toolpath_io.h), machine frame
//   draft.png, fine.png   the stock after each pass as the simulation mills it (or,
//                         without the simulation, the pass's tip heights), seen from above, +Y up
//   plan.json             passes, layers, distances, time estimates, link rates,
//                         gouge and residual figures, placement, settings; for the
//                         lattice fine pass, what `caustic post` needs to recompute the
//                         compensated path and check the band on what it writes
//                         (passes[fine].lattice.band_check, see PlanPath)
// plan.json is written last: its presence means the plan is complete.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "caustic/planner/cutter.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/plan.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"

namespace caustic::pipeline {

// The plan directory of a computed plan (`surface_name` goes into plan.json). `surface_file`
// is the surface's file, recorded relative to `dir` for the post's band check; when empty,
// `surface_name` relative to `dir`'s parent (a run's plan/ beside design/surface.pfm).
void writePlanDirectory(const std::filesystem::path& dir, const planner::Plan& plan, const planner::Machine& machine,
                        const planner::Tool& tool, const planner::Stock& stock, const planner::PlanOptions& options,
                        const std::string& surface_name, double surface_pixel_mm,
                        const std::filesystem::path& surface_file = {});

// The compensated tip path a plan's lattice fine pass was planned on and its path between
// samples (planner::Plan's compensated and compensated_between), with the band. They are not
// stored (at the paper's setup four 4580 x 4580 grids, 670 MB as doubles): plan.json's
// band_check records what makes them (the design surface's file, the margin, the fractions
// between samples; the tool's profile, the placement and the stock are recorded beside it)
// and the FNV-1a digest of each grid's doubles, so that the post recomputes them bit for bit.
struct PlanPath {
    planner::Heightmap compensated;
    std::vector<planner::PathBetween> between;
    char axis = 'x';
    planner::Band band;
};

// The path of the plan in `dir` whose plan.json is `plan_json` and whose stock is `stock`,
// from its design surface (`surface`, or the file plan.json names). Empty when the plan has
// no lattice fine pass, or when it was written before plan.json recorded band_check: then
// `unchecked` says so in one line. Throws InputError (one line) for a surface that is not
// there, cannot be read, or is not the one planned (a digest differs).
std::optional<PlanPath> recomputePlanPath(const std::filesystem::path& dir, const nlohmann::json& plan_json,
                                          const planner::Stock& stock,
                                          const std::optional<std::filesystem::path>& surface, std::string& unchecked);

// The passes of a plan directory, in order (rough.ctp, rest.ctp, draft.ctp, fine.ctp; any may be absent).
planner::Toolpath readPlanToolpath(const std::filesystem::path& plan_dir);

}  // namespace caustic::pipeline
