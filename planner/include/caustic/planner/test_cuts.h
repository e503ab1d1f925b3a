#pragma once
// Straight test cuts into the stock's top that measure the cutter and the
// machine on the real mill (the test coupon, docs/machining.md): a groove at a
// constant depth shows the cone's included angle in its width; a ramp whose
// depth changes by a few programming units along one straight move shows the
// machine's mechanical step in Z as treads on its floor.

#include <string>
#include <vector>

#include "caustic/planner/cutter.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/toolpath.h"

namespace caustic::planner {

// One straight cut of the tip from `from_mm` to `to_mm` (machine frame; z below the top).
struct TestCut {
    std::string name;  // what it measures ("groove", "ramp")
    Point3 from_mm;
    Point3 to_mm;
};

// The pass that makes them in order: a rapid at the safe height above each
// cut's start, a plunge to its depth at the fine plunge feed, the cut at the
// fine feed, a retract. Throws InputError for a cut that does not stay below
// `top_z_mm` at both ends.
ToolpathPass testCutsPass(const std::vector<TestCut>& cuts, const Tool& tool, const Machine& machine, double top_z_mm);

// The width at the top of a groove a cone cutter cuts `depth_mm` deep:
// tip + 2 depth tan(angle / 2); and the included angle (rad) a measured width
// says. Both throw InputError for a cutter other than a cone, a depth <= 0, a
// groove deeper than the cone (where the shank begins) or a width narrower than the tip.
double grooveWidthMm(const Tool& tool, double depth_mm);
double coneAngleFromGrooveRad(const Tool& tool, double depth_mm, double width_mm);

}  // namespace caustic::planner
