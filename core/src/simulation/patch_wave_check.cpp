#include "caustic/core/simulation/patch_wave_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "caustic/core/simulation/designed_spot.h"
#include "caustic/core/util/error.h"

namespace caustic {

std::vector<int> samplePatchCells(const PatchGrid& grid, int count) {
    if (count < 1) throw InputError("patches to check by wave optics must be at least 1, got " + std::to_string(count));
    std::vector<int> cells;
    const int n = std::min(count, grid.cells());
    const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int k = 0; k < n; ++k) {
        const int row = std::min(grid.rows - 1, static_cast<int>((k + 0.5) * grid.rows / n));
        const double f = (k + 0.5) * golden;
        const int col = std::min(grid.cols - 1, static_cast<int>((f - std::floor(f)) * grid.cols));
        cells.push_back(row * grid.cols + col);
    }
    std::sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    return cells;
}

PatchWaveCheck checkPatchesByWave(const Surface& designed, const Surface& milled, const PatchGrid& grid,
                                  const PatchWaveOptions& options) {
    // A copy of the whole face per window: this form is for small faces.
    return checkPatchesByWave(
        designed, [&](const Eigen::Vector2d&, const Eigen::Vector2d&) { return milled; }, grid, options);
}

PatchWaveCheck checkPatchesByWave(const Surface& designed, const MilledWindow& milled_window, const PatchGrid& grid,
                                  const PatchWaveOptions& options, const MilledWindow& alternative) {
    const auto t0 = std::chrono::steady_clock::now();
    PatchWaveCheck out;
    for (int cell : samplePatchCells(grid, options.patches)) {
        PatchWave p;
        p.cell = cell;
        p.centre_mm = grid.centreMm(cell);
        WaveOptions o = options.wave;
        o.window_origin_mm = p.centre_mm - Eigen::Vector2d::Constant(0.5 * grid.patch_mm);
        o.window_size_mm = Eigen::Vector2d::Constant(grid.patch_mm);
        o.wall.nx = o.wall.ny = 0;
        p.designed = propagateWave(designed, o);
        o.wall = p.designed.wall;
        p.milled = propagateWave(milled_window(o.window_origin_mm, o.window_size_mm), o);
        const std::vector<std::uint8_t> spot = designedSpot(p.designed.irradiance);
        p.designed_kept = lightKept(p.designed.irradiance, spot, o.wall.pixel_mm, p.designed.window_power_mm2);
        p.milled_kept = lightKept(p.milled.irradiance, spot, o.wall.pixel_mm, p.milled.window_power_mm2);
        if (alternative) {
            p.alternative = propagateWave(alternative(o.window_origin_mm, o.window_size_mm), o);
            p.alternative_kept =
                lightKept(p.alternative->irradiance, spot, o.wall.pixel_mm, p.alternative->window_power_mm2);
            out.mean_alternative_kept += p.alternative_kept;
        }
        out.mean_designed_kept += p.designed_kept;
        out.mean_milled_kept += p.milled_kept;
        out.patches.push_back(std::move(p));
    }
    out.mean_designed_kept /= out.patches.size();
    out.mean_milled_kept /= out.patches.size();
    out.mean_alternative_kept /= out.patches.size();
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace caustic
