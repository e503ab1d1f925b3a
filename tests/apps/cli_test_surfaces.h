#pragma once
// Small surfaces the command-line tests plan and post.

#include <cmath>

#include "caustic/core/lens/surface.h"

namespace caustic::test {

// A 3 x 2 mm surface at 0.02 mm with a dimple, 2 to 3 mm thick: the smallest plan with
// concave and convex stretches along its lines (its fine pass on the lattice by default).
inline Surface dimple() {
    Surface s = makeSlab(150, 100, 0.02, 3.0);
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) {
            const Eigen::Vector2d p = s.sampleMm(i, j) - Eigen::Vector2d(1.2, 1.0);
            s.at(i, j) = static_cast<float>(3.0 - std::exp(-p.squaredNorm() / 0.3));
        }
    s.base_thickness_mm = 2.0;
    return s;
}

}  // namespace caustic::test
