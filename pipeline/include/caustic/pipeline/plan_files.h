#pragma once
// A plan directory (`caustic plan`'s output):
//   draft.ctp, fine.ctp   the passes, in that order (planner/toolpath_io.h), machine frame
//   draft.png, fine.png   the stock after each pass as the simulation mills it (or,
//                         without the simulation, the pass's tip heights), seen from above, +Y up
//   plan.json             passes, layers, distances, time estimates, link rates,
//                         gouge and residual figures, placement, settings
// plan.json is written last: its presence means the plan is complete.

#include <filesystem>
#include <string>

#include "caustic/planner/cutter.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/plan.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"

namespace caustic::pipeline {

// The plan directory of a computed plan (`surface_name` goes into plan.json).
void writePlanDirectory(const std::filesystem::path& dir, const planner::Plan& plan, const planner::Machine& machine,
                        const planner::Tool& tool, const planner::Stock& stock, const planner::PlanOptions& options,
                        const std::string& surface_name, double surface_pixel_mm);

// The passes of a plan directory, in order (rough.ctp, rest.ctp, draft.ctp, fine.ctp; any may be absent).
planner::Toolpath readPlanToolpath(const std::filesystem::path& plan_dir);

}  // namespace caustic::pipeline
