#pragma once
// The simulator (docs/optics.md §6): photons through a lens (or off a mirror) onto
// the wall, in the optics frame of docs/frames-and-units.md.
//
// Lens: light from +z enters the flat face z = 0, leaves through the milled face
// z = -T(x, y) by the vector form of Snell's law, and lands on the wall z = -D.
// Mirror (surface.reflective): the coated face z = -T(x, y) reflects the light
// straight back to the wall z = +D, which the light is assumed to pass.
//
// The milled face interpolates the thickness samples (TraceOptions::normals):
// by default a smooth (C1) bicubic surface, or the bilinear interpolant, whose
// normal jumps at every cell edge and splits a caustic into lines and dots.
// Both continue the edge cells to the footprint's edge (half a pixel beyond the
// outermost sample centres) and reproduce a sampled plane exactly over the
// whole footprint. One refraction or reflection at the milled face; rays do not
// meet it twice.
//
// Photons start on a grid of strata over the footprint, one jittered photon
// each, row by row with Rng(seed, row); the per-thread images are fixed-point
// integers, so the image and all sums are the same, bit for bit, for any number
// of threads.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>

#include "caustic/core/lens/surface.h"
#include "caustic/core/util/image.h"
#include "caustic/core/util/progress.h"

namespace caustic {

// A rectangle of the wall cut into square pixels. Pixel (col, row) covers
// x in origin.x + [col, col + 1] * pixel and, image row 0 being the top of the
// picture (+y), y in origin.y + ny * pixel - [row + 1, row] * pixel; the same
// layout as Target.
struct WallGrid {
    Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();  // lower-left corner on the wall
    double pixel_mm = 0.1;                                // pixel side
    int nx = 0;                                           // columns; 0 with ny = 0: the surface's footprint
    int ny = 0;                                           // rows

    double widthMm() const { return nx * pixel_mm; }
    double heightMm() const { return ny * pixel_mm; }
};

// The lens's footprint on the wall at `pixel_mm` (ceil(W / pixel) x ceil(H /
// pixel) pixels, centred on the footprint; exactly the footprint when the pixel
// divides it). Throws InputError for a pixel <= 0 or non-finite.
WallGrid footprintWallGrid(const Surface& surface, double pixel_mm);

// How the tracer makes a surface out of the thickness samples.
enum class SurfaceNormals {
    // The bilinear interpolant, exactly (the same surface as sampleSurface()):
    // continuous heights, but the normal jumps at every cell edge, so each
    // cell's light lands on lines of its own and a caustic comes out striated.
    bilinear,
    // Catmull-Rom bicubic: the surface through the samples whose slope along
    // each axis at a sample is the central difference of its neighbours
    // (one-sided at the edges, where a ghost sample continues the edge
    // linearly; the edge cells' cubics continue to the footprint's edge). The
    // surface is C1, so the normal is continuous: a milled and polished lens.
    // Its curvature still steps at cell edges, and so may the irradiance, but
    // the caustic has no lines or gaps of the interpolation's making.
    smooth,
};

// The sun's angular diameter seen from the earth (degrees), and the largest
// source the tracer takes (degrees; beyond it a "source" is a room's light).
constexpr double kSunSourceDeg = 0.53;
constexpr double kMaxSourceDeg = 30.0;

struct TraceOptions {
    std::int64_t photons = 10'000'000;  // about this many: a grid of strata, one jittered photon each
    std::uint64_t seed = 1;             // the same seed gives the same image, bit for bit, on any thread count
    bool point_light = false;           // false: collimated light from +z travelling -z
    Eigen::Vector3d light_mm =
        Eigen::Vector3d(0.0, 0.0, 250.0);  // the point light; must be above the flat face (z > 0)
    double distance_mm =
        std::numeric_limits<double>::quiet_NaN();  // flat face to wall; <= 0 or NaN: surface.distance_mm
    bool fresnel = false;                          // unpolarised Fresnel transmittance at both faces (lenses only)
    // Point light only: aim the photons over the footprint grown by this much
    // on every side, for a piece of a larger lens (a lone micropatch): light then
    // reaches the milled face through the flat face beyond the piece's own
    // footprint, and the piece's sides are not walls. Only rays that meet the
    // milled face inside the footprint count; the others are lost (they belong
    // to the neighbours). Collimated photons aimed outside the footprint could
    // never reach it, so collimated tracing ignores the margin.
    double emission_margin_mm = 0.0;
    WallGrid wall;  // nx = ny = 0: footprintWallGrid(surface, wall.pixel_mm)
    SurfaceNormals normals = SurfaceNormals::smooth;
    // The light source's angular diameter as seen from the lens, in degrees
    // (the sun: 0.53; a lamp or a projector: sourceAngularDiameterDeg). 0: a
    // point (collimated light, or the point light's point). Each photon's
    // direction is turned from the central one (-z, or from the point light's
    // centre) by a draw uniform in solid angle over the source's disc, from a
    // stream of its own, so the photons start where they would without it.
    // The photon then refracts at the flat face and meets the milled face as
    // a point light's photon does. 0 leaves the trace exactly as it was.
    double source_deg = 0.0;
};

// The angular diameter (degrees) of a source `size_mm` across seen from
// `distance_mm`: 2 atan(size / (2 distance)). Throws InputError unless both are
// finite, the size >= 0 and the distance > 0.
double sourceAngularDiameterDeg(double size_mm, double distance_mm);

// "bilinear" or "smooth"; parseSurfaceNormals throws InputError for anything else.
const char* toString(SurfaceNormals normals);
SurfaceNormals parseSurfaceNormals(const std::string& name);

// Where the photons went. Every traced photon is in exactly one of the four
// bins; the powers obey traced = on_image + off_image + total_internal_reflection
// + lost + fresnel_reflected (the last is 0 without Fresnel).
struct PhotonAccounting {
    std::int64_t traced = 0;
    std::int64_t on_image = 0;                   // reached the wall inside the wall grid
    std::int64_t off_image = 0;                  // reached the wall plane outside it
    std::int64_t total_internal_reflection = 0;  // trapped at the milled face, dropped
    std::int64_t lost = 0;                       // left through the side, or never reach the wall plane
    double traced_power = 0.0;  // powers in mm² of flat-face irradiance 1 (collimated: the footprint area)
    double on_image_power = 0.0;
    double off_image_power = 0.0;
    double total_internal_reflection_power = 0.0;
    double lost_power = 0.0;
    double fresnel_reflected_power = 0.0;  // reflected away at the faces
};

struct TraceResult {
    // Irradiance on the wall grid, relative to the light on the flat face: a
    // flat slab under collimated light gives 1.0 (at the lens centre, for a
    // point light). Row 0 is the top of the wall rectangle.
    Image irradiance;
    WallGrid wall;             // the grid actually used
    double distance_mm = 0.0;  // the distance actually used
    PhotonAccounting accounting;
    std::int64_t strata_x = 0, strata_y = 0;  // the photon grid (traced = strata_x * strata_y)
    // Power-weighted landing points of every photon that reached the wall
    // plane (on or off the image), in wall coordinates.
    Eigen::Vector2d mean_mm = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov_mm2 = Eigen::Matrix2d::Zero();
    double seconds = 0.0;
    double photons_per_second = 0.0;
};

// Throws InputError (one line naming the value) for a surface checkSurface()
// rejects, photons < 1, a distance that is not finite and positive or does not
// clear the lens (a lens's wall must lie below its thickest point), a point
// light that is not finite or not above the flat face, a negative or
// non-finite emission margin, a source diameter outside [0, kMaxSourceDeg], or a
// bad wall grid.
void validate(const Surface& surface, const TraceOptions& options);

// Traces and splats (bilinearly, weights clamped at the grid's edges so that
// every photon landing inside the grid keeps all its power there). `progress`
// may be empty; it is called from the calling thread.
TraceResult tracePhotons(const Surface& surface, const TraceOptions& options, const Progress& progress = {});

// The milled face exactly as tracePhotons reads it (`normals`, the edge cells
// continued to the footprint's edge): T and its gradient at the n points
// (x0 + k pitch, y), k < n, which should lie on the footprint (points beyond it
// read its edge). Cheap: no scan of the surface.
void sampleTracedFaceRow(const Surface& surface, SurfaceNormals normals, double y_mm, double x0_mm, double pitch_mm,
                         int n, double* t_mm, double* gx, double* gy);

// Unpolarised Fresnel transmittance (mean of s and p) for a ray crossing from
// index n1 to n2 with cosines cos_i (incidence) and cos_t (refraction).
double fresnelTransmittance(double n1, double n2, double cos_i, double cos_t);

}  // namespace caustic
