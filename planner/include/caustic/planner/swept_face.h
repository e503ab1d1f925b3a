#pragma once
// The as-milled face at a fine pitch, exactly: a cone cutter (flat tip, cone,
// shank radius) swept along straight moves of its tip, evaluated at every node
// of a grid in closed form, in tiles.
//
// What it assumes (the machine's motion, UNVERIFIED for the EGX-600):
//  - between two commanded points the tip moves along the straight segment
//    joining them (no overshoot, no corner rounding, no following error);
//  - its height moves in mechanical steps: at every point of a move the tip's
//    z is the straight line's z rounded to the nearest multiple of
//    `mechanical_step_mm` (the machine file's mechanical_step_z_mm; counted from
//    z = 0, the work origin); 0 means a
//    continuous height. X and Y are taken as continuous (a step there moves
//    the cutter sideways by a fraction of a micron along a line).
// At a node q the material left is
//     min( top_z, min over moves, min over t of [ Q(z(t)) + phi(|q - p(t)|) ] ),
// the minimum over t found exactly: z + phi o distance is convex along a move,
// so its minimum is the clamped stationary point, and with the steps Q it is
// at that point, at the flat tip's edge, or at a step next to the stationary
// point (swept_face.cpp). Unlike removal.h nothing is sampled along the moves.
//
// Memory is bounded: the nodes are computed one tile of tile_px x tile_px at a
// time (per thread), each handed to a sink and forgotten; besides the moves
// the sweep holds an index of them (a few ints per move) and one tile per thread.

#include <cstddef>
#include <functional>
#include <vector>

#include "caustic/planner/cutter.h"
#include "caustic/planner/heightmap.h"
#include "caustic/planner/toolpath.h"

namespace caustic::planner {

// A straight move of the tip.
struct TipSegment {
    Point3 from_mm;
    Point3 to_mm;
};

// The nodes a face is computed on: node (i, j) at (x0 + (i + 1/2) p, y0 + (j + 1/2) p),
// the same convention as Heightmap.
struct NodeGrid {
    int nx = 0;
    int ny = 0;
    double pixel_mm = 0.01;
    double x0_mm = 0.0;
    double y0_mm = 0.0;
    double xMm(int i) const { return x0_mm + (i + 0.5) * pixel_mm; }
    double yMm(int j) const { return y0_mm + (j + 0.5) * pixel_mm; }
};

struct SweptFaceOptions {
    int tile_px = 128;                // nodes per tile side (>= 8)
    double mechanical_step_mm = 0.0;  // the tip's z moves in these steps (mm); 0: continuous
    double top_z_mm = 0.0;            // the stock's flat top before any cut (machine frame, mm)
    int threads = 0;                  // OpenMP threads; 0: the default
};

struct SweptFaceStats {
    long tiles = 0;                       // tiles computed (each handed to the sink once)
    int tile_px = 0;                      // their side (nodes); edge tiles are smaller
    std::size_t segments = 0;             // moves that reach below top_z (the others cannot cut)
    std::size_t max_tile_candidates = 0;  // the most moves any one tile considered
    double evaluations = 0.0;             // node-move pairs evaluated in closed form
    std::size_t tile_bytes = 0;           // working memory of one tile (its values), per thread
};

// Receives one finished tile: nodes [i0, i0 + w) x [j0, j0 + h), z row-major
// (w values per row, row 0 at j0). Called from several threads at once, for
// disjoint tiles.
using FaceTileSink = std::function<void(int i0, int j0, int w, int h, const double* z_mm)>;

// Throws InputError for a cutter other than a cone (its flat tip and cone are
// what the closed forms know), a grid without nodes or with a pitch <= 0, a
// tile under 8 nodes or a mechanical step < 0.
SweptFaceStats sweepFace(const std::vector<TipSegment>& moves, const Tool& tool, const NodeGrid& grid,
                         const SweptFaceOptions& options, const FaceTileSink& sink);

// The same into one Heightmap on `grid` (for tests and small faces).
Heightmap sweptFace(const std::vector<TipSegment>& moves, const Tool& tool, const NodeGrid& grid,
                    const SweptFaceOptions& options = {}, SweptFaceStats* stats = nullptr);

// A toolpath's moves as segments, every pass in order from its park position.
std::vector<TipSegment> toolpathSegments(const Toolpath& path);

}  // namespace caustic::planner
