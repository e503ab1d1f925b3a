#pragma once
// The EM's spatial index: a uniform grid over the samples' box in which each
// cell lists every kernel whose cut-off ellipse's bounding box reaches it.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "caustic/core/decomposition/gaussian_mixture.h"

namespace caustic {

// Cell c's kernels are entries start[c] .. start[c + 1] - 1, with each kernel's
// parameters copied in (structure of arrays), so that a sample streams through
// one contiguous run. Single precision: sample positions are floats, and the
// cut-off test and the kernel values need no more.
struct KernelGrid {
    Eigen::Vector2d lo_mm = Eigen::Vector2d::Zero();
    double cell_mm = 1.0;
    int nx = 1, ny = 1;
    std::size_t max_per_cell = 0;
    std::vector<int> start;
    std::vector<int> kernel;         // which kernel an entry is
    std::vector<float> mx, my;       // its mean
    std::vector<float> ia, ib2, ic;  // inverse covariance [[ia, ib2/2], [ib2/2, ic]]
    std::vector<float> norm;         // weight / (2 pi sqrt(det))

    // The cell holding (x, y), which must lie in [lo, hi] of the build.
    std::size_t cellOf(float x, float y) const {
        const int cx = std::min(static_cast<int>((x - lo_mm.x()) / cell_mm), nx - 1);
        const int cy = std::min(static_cast<int>((y - lo_mm.y()) / cell_mm), ny - 1);
        return static_cast<std::size_t>(cy) * nx + cx;
    }
};

// Cells of `cell_factor` times the median kernel's cut-off half-width (at most
// about 4 M cells) over the box [lo, hi]; `cutoff` in standard deviations.
KernelGrid buildKernelGrid(const std::vector<Gaussian>& kernels, const Eigen::Vector2d& lo_mm,
                           const Eigen::Vector2d& hi_mm, double cutoff, double cell_factor);

}  // namespace caustic
