#include "caustic/planner/removal.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "caustic/planner/compensate.h"

namespace caustic::planner {

Point3 passEnd(const ToolpathPass& pass, const Point3& from) {
    return pass.moves.empty() ? from : pass.moves.back().to;
}

Heightmap tipHeights(const Heightmap& g, const ToolpathPass& pass, const Point3& from) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    Heightmap tips(g.nx, g.ny, g.pixel_mm, g.x0_mm, g.y0_mm, kInf);
    auto stamp = [&](double x, double y, double z) {
        const long i = std::lround((x - g.x0_mm) / g.pixel_mm - 0.5), j = std::lround((y - g.y0_mm) / g.pixel_mm - 0.5);
        if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) return;  // outside the grid: nothing there to cut
        double& t = tips.at(static_cast<int>(i), static_cast<int>(j));
        t = std::min(t, z);
    };
    Point3 a = from;
    for (const ToolpathMove& m : pass.moves) {
        const Point3& b = m.to;
        const double len = std::hypot(b.x_mm - a.x_mm, b.y_mm - a.y_mm);
        const int n = std::max(1, static_cast<int>(std::ceil(len / g.pixel_mm - 1e-6)));
        if (len == 0.0) {
            stamp(b.x_mm, b.y_mm, std::min(a.z_mm, b.z_mm));
        } else {
            for (int k = 0; k <= n; ++k) {
                const double t = static_cast<double>(k) / n;
                stamp(a.x_mm + t * (b.x_mm - a.x_mm), a.y_mm + t * (b.y_mm - a.y_mm),
                      k == n ? b.z_mm : a.z_mm + t * (b.z_mm - a.z_mm));
            }
        }
        a = b;
    }
    return tips;
}

namespace {
Heightmap erode(const Heightmap& stock, const Heightmap& tips, const Tool& tool) {
    // min over p of tip(p) + phi = -max over p of (-tip(p) - phi): the compensation's dilation.
    Heightmap neg = tips;
    for (double& v : neg.z_mm) v = -v;
    const Heightmap d = compensate(neg, makeFootprint(tool, stock.pixel_mm));
    Heightmap out = stock;
    for (std::size_t k = 0; k < out.z_mm.size(); ++k) out.z_mm[k] = std::min(out.z_mm[k], -d.z_mm[k]);
    return out;
}
}  // namespace

Heightmap removeMaterial(const Heightmap& stock, const ToolpathPass& pass, const Point3& from, const Tool& tool) {
    return erode(stock, tipHeights(stock, pass, from), tool);
}

Heightmap removeMaterial(const Heightmap& stock, const Toolpath& path, const Tool& tool) {
    // The order does not matter for the result (a minimum over all samples); one erosion for all passes.
    Heightmap tips(stock.nx, stock.ny, stock.pixel_mm, stock.x0_mm, stock.y0_mm,
                   std::numeric_limits<double>::infinity());
    Point3 at = path.park_mm;
    for (const ToolpathPass& pass : path.passes) {
        const Heightmap t = tipHeights(stock, pass, at);
        for (std::size_t k = 0; k < tips.z_mm.size(); ++k) tips.z_mm[k] = std::min(tips.z_mm[k], t.z_mm[k]);
        at = passEnd(pass, at);
    }
    return erode(stock, tips, tool);
}

}  // namespace caustic::planner
