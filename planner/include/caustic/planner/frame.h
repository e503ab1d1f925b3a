#pragma once
// From the optics frame to the machine frame and back (docs/frames-and-units.md).
// The part lies flat face down on the table, milled face up: a
// half-turn about the optics X axis, (x, y, z) -> (x, -y, -z), which mirrors y,
// then a translation that puts the surface's footprint where the placement
// says in the stock and its flat face on the stock's floor. machineFromOptics
// is the one place this transform lives; everything else calls it.

#include <Eigen/Core>

#include "caustic/core/lens/surface.h"
#include "caustic/planner/heightmap.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/swept_face.h"
#include "caustic/planner/toolpath.h"

namespace caustic::planner {

// Where the part sits, in the machine frame (origin at the work origin: the
// stock's lower-left corner on its top face, stock.h).
struct PartPlacement {
    Eigen::Vector2d optics_origin_mm = Eigen::Vector2d::Zero();  // the surface's lower-left corner, optics frame
    double width_mm = 0.0;                                       // the surface's footprint along x (mm)
    double height_mm = 0.0;                                      // the surface's footprint along y (mm)
    double machine_x0_mm = 0.0;  // where the footprint's lower-left corner lands, machine frame (mm)
    double machine_y0_mm = 0.0;
    double floor_z_mm = -10.0;  // machine z of the flat face: the stock's floor, -thickness (mm)
};

// The part centred in the stock, flat face on the stock's floor. With
// `offset_mm` the footprint's lower-left corner goes there instead (machine frame).
PartPlacement placePart(const Surface& surface, const Stock& stock);
PartPlacement placePart(const Surface& surface, const Stock& stock, Eigen::Vector2d offset_mm);

// The half-turn about X, then the placement's translation; and its inverse.
Point3 machineFromOptics(const PartPlacement& placement, const Point3& optics);
Point3 opticsFromMachine(const PartPlacement& placement, const Point3& machine);

// Throws InputError for a part that cannot be milled there: a footprint larger
// than the machine's envelope or than the stock, or outside the stock; a
// surface thicker than the stock ("deeper than the stock": the flat face would
// be below the stock's floor). `what` names the surface.
void checkPlacement(const Surface& surface, const PartPlacement& placement, const Stock& stock, const Machine& machine,
                    const std::string& what);

// The milled face in the machine frame, at the surface's pitch: z = floor + T,
// rows mirrored (optics row j is machine row ny - 1 - j). `margin_px` more
// samples on each side (clipped to the stock) hold the part's lowest z, so that
// the passes clear a moat around the part instead of leaving stock against it.
Heightmap machineHeightmap(const Surface& surface, const PartPlacement& placement, int margin_px = 0,
                           const Stock* clip_to = nullptr);

// The inverse for heightmaps: an as-milled machine-frame heightmap (on the same
// pitch, aligned with the placement's footprint, covering it) back to a Surface
// in the optics frame, T = z - floor. `design` gives the optics the surface keeps
// (ior, distance, base thickness, reflective). Throws InputError if the heightmap
// does not cover the footprint on the design's grid.
Surface opticsSurface(const Heightmap& milled, const PartPlacement& placement, const Surface& design);

// The nodes of a fine as-milled face (swept_face.h) on the machine's lattice:
// every pixel_mm from the work origin, covering the placement's footprint with
// its edges (so a 0.01 mm pitch puts a node on every lattice point, and the
// fine pass's lines, on lattice rows, on node rows). Throws InputError for a
// pitch <= 0.
NodeGrid latticeFaceGrid(const PartPlacement& placement, double pixel_mm);
// The same over a window of the optics frame (lower-left corner, size; mm)
// instead of the whole footprint.
NodeGrid latticeFaceGrid(const PartPlacement& placement, double pixel_mm, const Eigen::Vector2d& optics_origin_mm,
                         const Eigen::Vector2d& size_mm);

// An optics-frame Surface whose samples are those nodes (machine row j is
// sample row ny - 1 - j), with the design's optics and thickness 0; a face's
// machine z goes in as T = z - floor (setFaceTile).
Surface opticsFaceShell(const NodeGrid& grid, const PartPlacement& placement, const Surface& design);
void setFaceTile(Surface& shell, const PartPlacement& placement, int i0, int j0, int w, int h, const double* z_mm);

// The table frame (the machine's own coordinates, stock.h) of a machine-frame point.
Point3 tableFromMachine(const Stock& stock, const Point3& machine);

// Throws InputError if any point of the toolpath (its park position and every
// move's end; the segments between stay inside their box) leaves the machine's
// envelope, or a feed move's tip goes below the stock's floor.
void checkToolpathFits(const Toolpath& path, const Stock& stock, const Machine& machine);

}  // namespace caustic::planner
