#pragma once
// The lens as a grid of micropatch cells, and each cell's proxy: the plane
// that sends the cell's central ray to its kernel's mean (docs/optics.md §5).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "caustic/core/lens/micropatch.h"

namespace caustic {

// rows x cols square cells of side patch_mm over
// [origin, origin + (cols, rows) * patch_mm], cell c = row * cols + col, row 0
// at the bottom (smallest y), like a Surface's samples.
struct PatchGrid {
    int rows = 0;
    int cols = 0;
    double patch_mm = 2.8;
    Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();

    int cells() const { return rows * cols; }
    double widthMm() const { return cols * patch_mm; }
    double heightMm() const { return rows * patch_mm; }
    Eigen::Vector2d centreMm(int cell) const {
        return origin_mm + patch_mm * Eigen::Vector2d(cell % cols + 0.5, cell / cols + 0.5);
    }
    std::vector<Eigen::Vector2d> centresMm() const;
};

// The rows x cols = m grid whose shape is closest to `aspect` (width / height)
// in the ratio's logarithm, centred on `centre_mm`. Throws InputError for
// m < 1, a patch <= 0 or an aspect that is not finite and positive.
PatchGrid makePatchGrid(int m, double aspect, double patch_mm, const Eigen::Vector2d& centre_mm);

// The same with the shape given; throws InputError (naming the values) unless
// rows * cols == m.
PatchGrid makePatchGrid(int m, int rows, int cols, double patch_mm, const Eigen::Vector2d& centre_mm);

// What the proxies and patches are designed for.
struct LensOptics {
    double distance_mm = 250.0;  // D: flat face to wall
    double ior = 1.49;           // the glass
    bool reflective = false;     // a first-surface mirror
    PatchLight light;            // collimated by default
};

// The gradient (dT/dx, dT/dy) of the plane through (centre, -thickness) that
// sends the light arriving there to `target_mm` on the wall. Returns false
// when no surface can (the deviation is beyond the glass's reach).
bool proxyGradient(const Eigen::Vector2d& centre_mm, double thickness_mm, const Eigen::Vector2d& target_mm,
                   const LensOptics& optics, Eigen::Vector2d& gradient);

}  // namespace caustic
