#include "caustic/core/lens/patch_grid.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "caustic/core/util/error.h"

namespace caustic {

std::vector<Eigen::Vector2d> PatchGrid::centresMm() const {
    std::vector<Eigen::Vector2d> out(cells());
    for (int c = 0; c < cells(); ++c) out[c] = centreMm(c);
    return out;
}

namespace {

PatchGrid centredGrid(int rows, int cols, double patch_mm, const Eigen::Vector2d& centre_mm) {
    PatchGrid g;
    g.rows = rows;
    g.cols = cols;
    g.patch_mm = patch_mm;
    g.origin_mm = centre_mm - 0.5 * patch_mm * Eigen::Vector2d(cols, rows);
    return g;
}

void checkPatch(double patch_mm) {
    if (!(patch_mm > 0.0) || !std::isfinite(patch_mm)) {
        std::ostringstream msg;
        msg << "patch size must be a positive number of mm, got " << patch_mm;
        throw InputError(msg.str());
    }
}

}  // namespace

PatchGrid makePatchGrid(int m, double aspect, double patch_mm, const Eigen::Vector2d& centre_mm) {
    if (m < 1) throw InputError("the number of patches must be at least 1, got " + std::to_string(m));
    checkPatch(patch_mm);
    if (!(aspect > 0.0) || !std::isfinite(aspect)) throw InputError("the lens aspect ratio must be positive");
    int best_rows = 1;
    double best = std::numeric_limits<double>::infinity();
    for (int rows = 1; rows <= m; ++rows) {
        if (m % rows) continue;
        const double misfit = std::abs(std::log(static_cast<double>(m / rows) / rows) - std::log(aspect));
        if (misfit < best - 1e-12) {
            best = misfit;
            best_rows = rows;
        }
    }
    return centredGrid(best_rows, m / best_rows, patch_mm, centre_mm);
}

PatchGrid makePatchGrid(int m, int rows, int cols, double patch_mm, const Eigen::Vector2d& centre_mm) {
    checkPatch(patch_mm);
    if (rows < 1 || cols < 1 || static_cast<long long>(rows) * cols != m) {
        std::ostringstream msg;
        msg << "a grid of " << rows << " x " << cols << " patches does not hold the " << m << " kernels";
        throw InputError(msg.str());
    }
    return centredGrid(rows, cols, patch_mm, centre_mm);
}

bool proxyGradient(const Eigen::Vector2d& centre_mm, double thickness_mm, const Eigen::Vector2d& target_mm,
                   const LensOptics& o, Eigen::Vector2d& gradient) {
    const Eigen::Vector3d exit(centre_mm.x(), centre_mm.y(), -thickness_mm);
    Eigen::Vector3d incident(0.0, 0.0, -1.0);
    if (o.light.point)
        incident = (o.reflective ? exit - o.light.position_mm : exit - flatFaceEntry(o.light.position_mm, exit, o.ior))
                       .normalized();
    const Eigen::Vector3d wall(target_mm.x(), target_mm.y(), o.reflective ? o.distance_mm : -o.distance_mm);
    return facetGradient(incident, (wall - exit).normalized(), o.ior, o.reflective, gradient);
}

}  // namespace caustic
