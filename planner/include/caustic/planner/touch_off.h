#pragma once
// Where to set the Z origin of every tool of a job: a point on the stock's top
// face (z = 0, the work origin's height) that no pass cuts, the same XY for
// each tool, so that the second tool's zero is the first's.

#include <optional>
#include <vector>

#include "caustic/planner/toolpath.h"

namespace caustic::planner {

// The passes cut within the XY box of their moves below the top, grown by each
// pass's cutter radius (`reach_mm`, one per pass: the shank's, the widest the
// cutter is); the point is the middle of the widest strip of stock outside that
// box, at least `clearance_mm` from the box and from the stock's edge (the stock
// spans size_x_mm x size_y_mm from the origin). Empty when no strip is that
// wide: the passes cut the whole top.
std::optional<Point3> touchOffPoint(const Toolpath& path, const std::vector<double>& reach_mm, double size_x_mm,
                                    double size_y_mm, double clearance_mm = 0.5);

}  // namespace caustic::planner
