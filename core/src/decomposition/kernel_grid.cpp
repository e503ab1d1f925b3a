#include "caustic/core/decomposition/kernel_grid.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace caustic {

KernelGrid buildKernelGrid(const std::vector<Gaussian>& kernels, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                           double c, double cell_factor) {
    const int m = static_cast<int>(kernels.size());
    std::vector<double> hx(m), hy(m), reach(m);
    for (int j = 0; j < m; ++j) {
        hx[j] = c * std::sqrt(kernels[j].cov_mm2(0, 0));
        hy[j] = c * std::sqrt(kernels[j].cov_mm2(1, 1));
        reach[j] = std::max(hx[j], hy[j]);
    }
    std::nth_element(reach.begin(), reach.begin() + m / 2, reach.end());
    const Eigen::Vector2d extent = (hi - lo).cwiseMax(1e-9);
    KernelGrid ix;
    ix.lo_mm = lo;
    ix.cell_mm = std::max(cell_factor * reach[m / 2], 1e-9);
    // At most about 4 M cells, whatever the kernels do.
    ix.cell_mm = std::max(ix.cell_mm, std::sqrt(extent.x() * extent.y() / 4.0e6));
    ix.nx = static_cast<int>(extent.x() / ix.cell_mm) + 1;
    ix.ny = static_cast<int>(extent.y() / ix.cell_mm) + 1;

    struct Range {
        int x0, x1, y0, y1;
    };
    std::vector<Range> ranges(m);
    const std::size_t cells = static_cast<std::size_t>(ix.nx) * ix.ny;
    ix.start.assign(cells + 1, 0);
    for (int j = 0; j < m; ++j) {
        const Eigen::Vector2d& mu = kernels[j].mean_mm;
        auto axisCell = [&](double v, double origin, int count) {
            return static_cast<int>(std::clamp(std::floor((v - origin) / ix.cell_mm), -1.0, double(count)));
        };
        Range r{axisCell(mu.x() - hx[j], lo.x(), ix.nx), axisCell(mu.x() + hx[j], lo.x(), ix.nx),
                axisCell(mu.y() - hy[j], lo.y(), ix.ny), axisCell(mu.y() + hy[j], lo.y(), ix.ny)};
        r.x0 = std::max(r.x0, 0);
        r.y0 = std::max(r.y0, 0);
        r.x1 = std::min(r.x1, ix.nx - 1);
        r.y1 = std::min(r.y1, ix.ny - 1);
        ranges[j] = r;
        for (int y = r.y0; y <= r.y1; ++y)
            for (int x = r.x0; x <= r.x1; ++x) ++ix.start[static_cast<std::size_t>(y) * ix.nx + x + 1];
    }
    ix.max_per_cell = 0;
    for (std::size_t k = 1; k <= cells; ++k) {
        ix.max_per_cell = std::max<std::size_t>(ix.max_per_cell, ix.start[k]);
        ix.start[k] += ix.start[k - 1];
    }
    const std::size_t entries = ix.start[cells];
    ix.kernel.resize(entries);
    for (auto* v : {&ix.mx, &ix.my, &ix.ia, &ix.ib2, &ix.ic, &ix.norm}) v->resize(entries);
    std::vector<int> fill(ix.start.begin(), ix.start.end() - 1);
    for (int j = 0; j < m; ++j) {
        const Eigen::Matrix2d& cov = kernels[j].cov_mm2;
        const double a = cov(0, 0), b = 0.5 * (cov(0, 1) + cov(1, 0)), d = cov(1, 1), det = a * d - b * b;
        const Range& r = ranges[j];
        for (int y = r.y0; y <= r.y1; ++y)
            for (int x = r.x0; x <= r.x1; ++x) {
                const int e = fill[static_cast<std::size_t>(y) * ix.nx + x]++;
                ix.kernel[e] = j;
                ix.mx[e] = static_cast<float>(kernels[j].mean_mm.x());
                ix.my[e] = static_cast<float>(kernels[j].mean_mm.y());
                ix.ia[e] = static_cast<float>(d / det);
                ix.ib2[e] = static_cast<float>(-2.0 * b / det);
                ix.ic[e] = static_cast<float>(a / det);
                ix.norm[e] = static_cast<float>(kernels[j].weight / (2.0 * std::numbers::pi * std::sqrt(det)));
            }
    }
    return ix;
}

}  // namespace caustic
