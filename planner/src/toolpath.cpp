#include "caustic/planner/toolpath.h"

#include <algorithm>
#include <cmath>

namespace caustic::planner {

PathLength passLength(const ToolpathPass& pass, const Point3& from) {
    PathLength out;
    Point3 at = from;
    for (const ToolpathMove& m : pass.moves) {
        const double d = std::hypot(m.to.x_mm - at.x_mm, m.to.y_mm - at.y_mm, m.to.z_mm - at.z_mm);
        out.total_mm += d;
        if (m.kind != MoveKind::Rapid) out.feed_mm += d;
        at = m.to;
    }
    return out;
}

const std::string& passTool(const Toolpath& path, const ToolpathPass& pass) {
    return pass.tool.empty() ? path.tool : pass.tool;
}

std::vector<ToolRun> toolRuns(const Toolpath& path) {
    std::vector<ToolRun> runs;
    for (std::size_t k = 0; k < path.passes.size(); ++k) {
        const std::string& t = passTool(path, path.passes[k]);
        if (runs.empty() || runs.back().tool != t) runs.push_back({t, k, k});
        runs.back().end_pass = k + 1;
    }
    return runs;
}

Toolpath runToolpath(const Toolpath& path, const ToolRun& run) {
    Toolpath out;
    out.machine = path.machine;
    out.tool = run.tool;
    out.park_mm = path.park_mm;
    for (std::size_t k = run.first_pass; k < run.end_pass && k < path.passes.size(); ++k) {
        out.passes.push_back(path.passes[k]);
        out.passes.back().tool.clear();
    }
    return out;
}

Box3 toolpathBounds(const Toolpath& path) {
    Box3 box;
    for (const ToolpathPass& pass : path.passes)
        for (const ToolpathMove& m : pass.moves) {
            if (box.empty) {
                box.lo = box.hi = m.to;
                box.empty = false;
                continue;
            }
            box.lo = {std::min(box.lo.x_mm, m.to.x_mm), std::min(box.lo.y_mm, m.to.y_mm),
                      std::min(box.lo.z_mm, m.to.z_mm)};
            box.hi = {std::max(box.hi.x_mm, m.to.x_mm), std::max(box.hi.y_mm, m.to.y_mm),
                      std::max(box.hi.z_mm, m.to.z_mm)};
        }
    return box;
}

}  // namespace caustic::planner
