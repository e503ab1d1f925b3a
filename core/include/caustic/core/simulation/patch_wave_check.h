#pragma once
// The wave-optics check of a lens, patch by patch (docs/optics.md §8): a sample of
// its micropatch cells, each window carried to the wall by wave optics from
// the designed surface and from another one (the as-milled face), on the same
// wall (where the designed window's rays land), and the light each keeps in
// the designed window's 99 % spot.

#include <functional>
#include <optional>
#include <vector>

#include "caustic/core/lens/patch_grid.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/simulation/wave_optics.h"

namespace caustic {

struct PatchWaveOptions {
    int patches = 4;   // cells to sample, spread evenly over the grid (all of them if it has fewer)
    WaveOptions wave;  // wavelengths, pitch, transform cap, wall pixel; the window and wall are set per cell
};

struct PatchWave {
    int cell = 0;
    Eigen::Vector2d centre_mm = Eigen::Vector2d::Zero();
    WaveResult designed;  // both on designed.wall
    WaveResult milled;
    double designed_kept = 0.0;  // light kept in the designed spot (of the window's light)
    double milled_kept = 0.0;
    // The same window of a second as-milled face, if one was given (e.g. the same cut
    // with another model of the machine), on the same wall.
    std::optional<WaveResult> alternative;
    double alternative_kept = 0.0;
};

struct PatchWaveCheck {
    std::vector<PatchWave> patches;
    double mean_designed_kept = 0.0;
    double mean_milled_kept = 0.0;
    double mean_alternative_kept = 0.0;  // when the patches have an alternative
    double seconds = 0.0;
};

// Up to `count` cells spread over the grid, in increasing order: the k-th in
// row (k + 1/2) rows / count and column frac((k + 1/2) 0.618...) cols (a
// Kronecker sequence), so rows and columns are sampled alike; all the cells if
// the grid has fewer. Throws InputError for count < 1.
std::vector<int> samplePatchCells(const PatchGrid& grid, int count);

// Throws InputError for a cell window outside either surface's footprint (or
// anything propagateWave refuses).
PatchWaveCheck checkPatchesByWave(const Surface& designed, const Surface& milled, const PatchGrid& grid,
                                  const PatchWaveOptions& options);

// The as-milled face of one window (lower-left corner, size; mm, optics frame),
// made when the window is checked: a face fine enough for the machine's steps
// is too large to hold for the whole lens. It must cover the window.
using MilledWindow = std::function<Surface(const Eigen::Vector2d& origin_mm, const Eigen::Vector2d& size_mm)>;

// The same with each window's as-milled face from `milled_window`, and from
// `alternative` too if it is given.
PatchWaveCheck checkPatchesByWave(const Surface& designed, const MilledWindow& milled_window, const PatchGrid& grid,
                                  const PatchWaveOptions& options, const MilledWindow& alternative = {});

}  // namespace caustic
