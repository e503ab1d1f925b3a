#pragma once
// Exact tool-tip compensation (docs/machining.md): for a top face S and a cutter of
// profile phi, the lowest tip height at p that does not cut into S,
//     z_tip(p) = max over |q - p| <= r_shank of [ S(q) - phi(|q - p|) ],
// a morphological dilation, over the grid's samples (q and p both on it), the
// shank included. Samples of S at -infinity constrain nothing; outside the grid
// nothing is constrained either.

#include <cstdint>
#include <vector>

#include "caustic/planner/cutter.h"
#include "caustic/planner/heightmap.h"

namespace caustic::planner {

// The cutter at a grid pitch: every offset (dx, dy) in pixels within the
// shank's radius, with phi at its distance, sorted by distance (so phi never
// decreases along the list).
struct Footprint {
    double pixel_mm = 0.02;
    int radius_px = 0;             // the largest |dx| or |dy|
    std::vector<int> dx, dy;       // offsets (px)
    std::vector<std::int64_t> d2;  // dx^2 + dy^2
    std::vector<double> phi_mm;    // profileHeight at the offset's distance (mm)
};
Footprint makeFootprint(const Tool& tool, double pixel_mm);

struct CompensateOptions {
    int threads = 0;  // OpenMP threads; 0: the default
};

// The reference: every offset for every sample.
Heightmap compensateBruteForce(const Heightmap& surface, const Footprint& footprint);

// The same values, bit for bit, fast: offsets visited nearest first, and a
// sample stops as soon as the highest S within the offsets' reach (block
// maxima over nested squares) minus the next phi cannot beat the best found;
// the skipped offsets are provably no higher, so the maximum is unchanged.
// A profile of at most four flat levels (a flat end mill) goes another way,
// also exact: the maximum over each level's disc from row segments (sparse
// tables of maxima along the rows), minus the level's phi.
Heightmap compensate(const Heightmap& surface, const Footprint& footprint, const CompensateOptions& options = {});

// Statistics of the last compensate() call on this thread, for the benchmark:
// offsets evaluated per sample.
double lastCompensateOffsetsPerSample();

}  // namespace caustic::planner
