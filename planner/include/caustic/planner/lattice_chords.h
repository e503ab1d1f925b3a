#pragma once
// The fine pass on the machine's lattice (docs/machining.md "Cutting on a lattice",
// docs/optics.md §8): along one run of a raster line, vertices that are lattice
// points of the machine, joined by the fewest straight chords that stay inside
// a thin band around the compensated tip path at every point of the run.
//
// The path p(s) is the compensated samples (s_k, z_k) joined linearly (the
// compensation is exact on the grid, nowhere else). A lattice point (m ds, n dz)
// is a candidate where p - below <= n dz <= p + above at s = m ds. A chord
// between two candidates is admissible when it stays in the band at every
// sample strictly between them: chord and path are both linear between
// breakpoints, so that is every point of the chord. The fewest chords is a
// shortest path over the candidates (a DAG in s), not a greedy walk, which
// leaves itself at the band's edge with no admissible next chord.
//
// Where no candidate lies in the band at a column (the top of a dome or the
// bottom of a dip between two levels, a flat at a height between two levels, a
// step at a patch border), that column's candidate is the best lattice point
// there: the lowest one not below the band (n = ceil((p - below) / dz)). Such a
// gap is crossed by chords inside a widened band (never more below, up to one
// z step above: every column has a point in it; at most 300 columns long),
// starting from a gap's column or the column before one; and any candidate
// reaches the next column over.
// Each chord costs one, more for leaving the band and for its squared deviation
// from the path (LatticeChordOptions): the fewest chords that stay close to the
// path; the vertices off the band are counted. Vertices exactly on the
// straight line between their neighbours are dropped (they change nothing).

#include <cstdint>
#include <vector>

#include "caustic/planner/machine.h"

namespace caustic::planner {

// How far the cut path may lie from the compensated tip path (mm).
struct Band {
    double above_mm = 0.002;  // above the path: material left
    double below_mm = 0.001;  // below it: a micron is fifty times finer than the EGX-600's repeatability
};

struct LatticeChordOptions {
    Band band;
    int max_chord_columns = 2000;  // the longest chord considered, in lattice columns (bounds the search)
    // What a chord costs in the search: 1, plus off_band_chord if it leaves the band, plus
    // deviation_weight times its squared deviation from the path integrated along it (mm^3; 1e6:
    // one chord per um^2 mm). The weight keeps the cut close to its path so that neighbouring lines
    // agree: two lines 0.02 mm apart that sit 1 um differently above their paths are a slope error
    // of 0.05 across the lines (6 mm on the wall at 250 mm); the coupon keeps 0.82 / 0.37 / 0.73 of
    // its spots' light with it, 0.78 / 0.32 / 0.63 without (bench/RESULTS.md, "The coupon").
    // deviation_weight 0 and a large off_band_chord: the fewest chords in the band.
    double off_band_chord = 1.0;
    double deviation_weight = 1e6;  // per mm^3
};

// One run's vertices in lattice units: s = s_steps * lattice.xy_mm, z = z_steps * lattice.z_mm.
struct LatticeRun {
    std::vector<std::int64_t> s_steps;  // increasing
    std::vector<std::int64_t> z_steps;
    // true: the vertex and the chord to it lie inside the band; false: the vertex is the best
    // lattice point of a column with none in the band, or the chord to it crosses a gap
    std::vector<bool> in_band;
    std::size_t off_band_vertices = 0;  // count of in_band == false
};

// The run from the lattice column nearest s_mm.front() to the one nearest
// s_mm.back(); s_mm strictly increasing, the path held constant beyond its ends.
// Its end vertices depend only on the path at those columns (the in-band point
// nearest it, else the best lattice point), so two runs that meet there agree.
LatticeRun latticeChords(const std::vector<double>& s_mm, const std::vector<double>& z_mm, const Lattice& lattice,
                         const LatticeChordOptions& options = {});

// The path's height at s (linear between samples, constant beyond the ends).
double pathHeightAt(const std::vector<double>& s_mm, const std::vector<double>& z_mm, double s);

}  // namespace caustic::planner
