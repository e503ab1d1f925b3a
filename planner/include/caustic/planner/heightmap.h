#pragma once
// A heightfield in the machine frame: the z of a top face (the part, the
// stock, or the tool tip's lowest safe height) sampled on a regular grid.

#include <cstddef>
#include <limits>
#include <vector>

namespace caustic::planner {

struct Heightmap {
    int nx = 0;                // samples along machine X
    int ny = 0;                // samples along machine Y
    double pixel_mm = 0.02;    // sample pitch (mm); sample (i, j) sits at (x0 + (i + 1/2) p, y0 + (j + 1/2) p)
    double x0_mm = 0.0;        // lower-left corner of the sampled rectangle, machine X (mm)
    double y0_mm = 0.0;        // lower-left corner of the sampled rectangle, machine Y (mm)
    std::vector<double> z_mm;  // row-major, row 0 at the smallest Y; -infinity: no constraint there

    Heightmap() = default;
    Heightmap(int nx_, int ny_, double pixel, double x0, double y0, double fill)
        : nx(nx_), ny(ny_), pixel_mm(pixel), x0_mm(x0), y0_mm(y0), z_mm(static_cast<std::size_t>(nx_) * ny_, fill) {}

    double& at(int i, int j) { return z_mm[static_cast<std::size_t>(j) * nx + i]; }
    double at(int i, int j) const { return z_mm[static_cast<std::size_t>(j) * nx + i]; }
    double xMm(int i) const { return x0_mm + (i + 0.5) * pixel_mm; }
    double yMm(int j) const { return y0_mm + (j + 0.5) * pixel_mm; }
    bool sameGrid(const Heightmap& o) const {
        return nx == o.nx && ny == o.ny && pixel_mm == o.pixel_mm && x0_mm == o.x0_mm && y0_mm == o.y0_mm;
    }
};

}  // namespace caustic::planner
