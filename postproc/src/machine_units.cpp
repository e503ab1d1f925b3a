#include "caustic/postproc/machine_units.h"

#include <cassert>
#include <cmath>
#include <limits>

namespace caustic::postproc {

StepPoint quantise(const planner::Point3& p, double step_mm, double slope_bound) {
    assert(step_mm > 0.0 && slope_bound >= 0.0);
    constexpr double kOnGrid = 1e-6;  // of a step
    StepPoint q;
    q.x = static_cast<std::int64_t>(std::llround(p.x_mm / step_mm));
    q.y = static_cast<std::int64_t>(std::llround(p.y_mm / step_mm));
    const double shift =
        std::hypot(static_cast<double>(q.x) * step_mm - p.x_mm, static_cast<double>(q.y) * step_mm - p.y_mm);
    const double raise = shift > kOnGrid * step_mm ? slope_bound * shift : 0.0;
    q.z = static_cast<std::int64_t>(std::ceil((p.z_mm + raise) / step_mm - kOnGrid));
    return q;
}

std::vector<bool> mergeOneSided(const std::vector<StepPoint>& pts, double tolerance_steps) {
    const std::size_t n = pts.size();
    std::vector<bool> keep(n, false);
    if (n == 0) return keep;
    keep.front() = keep.back() = true;
    if (n <= 2) return keep;
    constexpr double inf = std::numeric_limits<double>::infinity();
    std::size_t a = 0, cand = 1;
    double lo = -inf, hi = inf;
    auto along = [&](std::size_t anchor, std::size_t k, double& dot, bool& collinear) {
        // The XY direction is that of the first point after the anchor.
        const double ux = static_cast<double>(pts[anchor + 1].x - pts[anchor].x);
        const double uy = static_cast<double>(pts[anchor + 1].y - pts[anchor].y);
        const double dx = static_cast<double>(pts[k].x - pts[anchor].x);
        const double dy = static_cast<double>(pts[k].y - pts[anchor].y);
        collinear = dx * uy - dy * ux == 0.0 && (ux != 0.0 || uy != 0.0);
        dot = dx * ux + dy * uy;
    };
    for (std::size_t j = 2; j < n; ++j) {
        double dot_c = 0.0, dot_j = 0.0;
        bool col_c = false, col_j = false;
        along(a, cand, dot_c, col_c);
        along(a, j, dot_j, col_j);
        bool merge = col_c && col_j && dot_c > 0.0 && dot_j > dot_c;
        if (merge) {
            const double za = static_cast<double>(pts[a].z);
            const double zc = static_cast<double>(pts[cand].z);
            const double lo2 = std::max(lo, (zc - za) / dot_c);
            const double hi2 = std::min(hi, (zc + tolerance_steps - za) / dot_c);
            const double s = (static_cast<double>(pts[j].z) - za) / dot_j;
            merge = lo2 <= s && s <= hi2;
            if (merge) {
                lo = lo2;
                hi = hi2;
            }
        }
        if (!merge) {
            keep[cand] = true;
            a = cand;
            lo = -inf;
            hi = inf;
        }
        cand = j;
    }
    keep[cand] = true;
    return keep;
}

}  // namespace caustic::postproc
