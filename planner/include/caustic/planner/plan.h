#pragma once
// The whole planning step: a Surface in, the draft and fine toolpaths out,
// with their time estimates and, on request, the simulated as-milled result
// and its gouge and residual figures. `caustic plan` and the benchmark call it.

#include <optional>

#include "caustic/core/lens/surface.h"
#include "caustic/core/util/progress.h"
#include "caustic/planner/cutter.h"
#include "caustic/planner/estimate.h"
#include "caustic/planner/frame.h"
#include "caustic/planner/heightmap.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/raster.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"

namespace caustic::planner {

struct PlanOptions {
    char axis = 'x';                           // raster lines along 'x' or 'y', both passes
    bool zigzag = true;                        // false: one-way lines, retracting after each
    double tolerance_mm = 0.005;               // one-sided simplification tolerance (mm), < the machine's resolution
    double margin_mm = 1.0;                    // moat cleared around the part, clipped to the stock (mm)
    std::optional<Eigen::Vector2d> offset_mm;  // the part's lower-left corner in the machine frame; centred when absent
    bool draft = true;                         // plan the draft pass
    bool fine = true;                          // plan the fine pass
    bool simulate = true;  // sweep the passes through the stock: as-milled heightmaps and their figures
    // A roughing tool (a flat or ball end mill): it roughs first in layers of its own (its [draft]
    // conditions), leaving its draft.leave_mm; the tool's draft then cuts only the rest (RestOptions)
    // where the simulated material is left above its own target, then the fine pass as without it.
    std::optional<Tool> rough_tool;
    RestOptions rest;
};

// What the simulation says about a pass, over the part's footprint (not the moat).
struct MilledFigures {
    std::string tool;              // the tool that cut the pass
    double target_leave_mm = 0.0;  // the target: the surface plus this (the pass's leave; 0 for the fine pass)
    double max_gouge_mm = 0.0;     // deepest cut below the target
    double max_residual_mm = 0.0;  // most material left above the target
    double rms_residual_mm = 0.0;
    double reached_fraction = 0.0;   // samples left within tolerance + 1e-6 of the target
    double predicted_cusp_mm = 0.0;  // cusp of the stepover on the surface's steepest slope across the lines
};

struct PlanTimings {
    double compensate_s = 0.0, rough_s = 0.0, draft_s = 0.0, fine_s = 0.0, estimate_s = 0.0, simulate_s = 0.0;
};

struct Plan {
    PartPlacement placement;
    Heightmap part;         // the target top face, machine frame, with the moat
    Heightmap compensated;  // the lowest safe tip height over it
    Toolpath toolpath;  // passes: rough and rest (with a roughing tool) or draft (if planned), then fine (if planned)
    TimeEstimate estimate;
    std::vector<Heightmap> milled;       // with simulate: the stock after each pass
    std::vector<MilledFigures> figures;  // with simulate: one per pass
    std::optional<Point3>
        touch_off_mm;        // with a roughing tool: where each tool's Z origin is set (touchOffPoint), if anywhere
    double max_slope = 0.0;  // steepest slope of the part across the lines
    PlanTimings timings;
};

// Throws InputError (naming `what`) for a surface, machine, tool or stock that
// cannot be planned: see checkSurface, validate and checkPlacement. With a
// roughing tool the rough pass is simulated even without `simulate` (the rest
// needs what it leaves).
Plan planSurface(const Surface& surface, const Machine& machine, const Tool& tool, const Stock& stock,
                 const PlanOptions& options, const std::string& what, const Progress& progress = {});

}  // namespace caustic::planner
