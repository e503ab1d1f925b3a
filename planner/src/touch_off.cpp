#include "caustic/planner/touch_off.h"

#include <algorithm>

namespace caustic::planner {

std::optional<Point3> touchOffPoint(const Toolpath& path, const std::vector<double>& reach, double sx, double sy,
                                    double clearance) {
    double x0 = sx, y0 = sy, x1 = 0.0, y1 = 0.0;  // the cut box, empty
    for (std::size_t k = 0; k < path.passes.size(); ++k) {
        const double r = k < reach.size() ? reach[k] : 0.0;
        for (const ToolpathMove& m : path.passes[k].moves)
            if (m.to.z_mm < 0.0) {
                x0 = std::min(x0, m.to.x_mm - r), x1 = std::max(x1, m.to.x_mm + r);
                y0 = std::min(y0, m.to.y_mm - r), y1 = std::max(y1, m.to.y_mm + r);
            }
    }
    if (x1 < x0) return Point3{0.5 * sx, 0.5 * sy, 0.0};  // nothing below the top
    struct Strip {
        double width;
        Point3 middle;
    };
    const double cx = 0.5 * (std::max(0.0, x0) + std::min(sx, x1)), cy = 0.5 * (std::max(0.0, y0) + std::min(sy, y1));
    const Strip strips[] = {{x0, {0.5 * x0, cy, 0.0}},
                            {sx - x1, {0.5 * (x1 + sx), cy, 0.0}},
                            {y0, {cx, 0.5 * y0, 0.0}},
                            {sy - y1, {cx, 0.5 * (y1 + sy), 0.0}}};
    const Strip* best = &strips[0];
    for (const Strip& s : strips)
        if (s.width > best->width) best = &s;
    if (!(best->width >= 2.0 * clearance)) return std::nullopt;
    return best->middle;
}

}  // namespace caustic::planner
