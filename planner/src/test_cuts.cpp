#include "caustic/planner/test_cuts.h"

#include <algorithm>
#include <cmath>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic::planner {

ToolpathPass testCutsPass(const std::vector<TestCut>& cuts, const Tool& tool, const Machine& m, double top_z_mm) {
    ToolpathPass p;
    p.name = "test cuts";
    p.raster_axis = 'x';
    p.stepover_mm = tool.fine.stepover_mm;
    p.feed_mm_s = std::min(tool.fine.feed_mm_s, m.max_feed_xy_mm_s);
    p.plunge_feed_mm_s = std::min(tool.fine.plunge_feed_mm_s, m.max_feed_z_mm_s);
    p.rapid_mm_s = m.rapid_xy_mm_s;
    p.spindle_rpm = std::clamp(tool.fine.spindle_rpm, m.spindle_min_rpm, m.spindle_max_rpm);
    p.safe_z_mm = top_z_mm + m.safe_z_mm;
    for (const TestCut& c : cuts) {
        if (!(c.from_mm.z_mm < top_z_mm && c.to_mm.z_mm < top_z_mm))
            throw InputError("test cut '" + c.name + "' must run below the stock's top");
        p.moves.push_back({MoveKind::Rapid, {c.from_mm.x_mm, c.from_mm.y_mm, p.safe_z_mm}});
        p.moves.push_back({MoveKind::Plunge, c.from_mm});
        p.moves.push_back({MoveKind::Cut, c.to_mm});
        p.moves.push_back({MoveKind::Rapid, {c.to_mm.x_mm, c.to_mm.y_mm, p.safe_z_mm}});
    }
    return p;
}

namespace {

void checkGroove(const Tool& t, double depth_mm) {
    if (t.shape != CutterShape::Cone)
        throw InputError("a groove measures a cone cutter's angle; '" + t.name + "' is not a cone");
    if (!(depth_mm > 0.0)) throw InputError("a groove's depth must be > 0 mm, got " + trimmedFixed(depth_mm, 4));
    if (!(profileHeight(t, 0.5 * t.shank_diameter_mm) >= depth_mm))
        throw InputError("a groove " + trimmedFixed(depth_mm, 4) + " mm deep reaches above the cone of '" + t.name +
                         "'");
}

}  // namespace

double grooveWidthMm(const Tool& t, double depth_mm) {
    checkGroove(t, depth_mm);
    return t.tip_diameter_mm + 2.0 * depth_mm * std::tan(0.5 * t.cone_angle_rad);
}

double coneAngleFromGrooveRad(const Tool& t, double depth_mm, double width_mm) {
    checkGroove(t, depth_mm);
    if (!(width_mm > t.tip_diameter_mm))
        throw InputError("a groove " + trimmedFixed(width_mm, 4) + " mm wide is not wider than the tip");
    return 2.0 * std::atan(0.5 * (width_mm - t.tip_diameter_mm) / depth_mm);
}

}  // namespace caustic::planner
