#pragma once
// The lens: a thickness map in the optics frame (docs/frames-and-units.md).
// The flat face lies in z = 0 facing the light (+z); the milled face is
// z = -T(x, y), T the glass thickness in mm. For a first-surface mirror the same
// map describes the mirror z = -T(x, y), seen from above.

#include <Eigen/Core>
#include <filesystem>
#include <vector>

namespace caustic {

struct Surface {
    int nx = 0;              // samples along x
    int ny = 0;              // samples along y
    double pixel_mm = 0.02;  // sample pitch; sample (i, j) sits at origin + (i + 1/2, j + 1/2) * pixel
    Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();  // lower-left corner of the sampled rectangle
    std::vector<float> thickness_mm;  // row-major, row 0 at the bottom (smallest y), as a PFM stores it
    double base_thickness_mm = 0.0;   // the thinnest glass the design keeps (mm)
    double ior = 1.49;                // refractive index of the glass (PMMA)
    double distance_mm = 250.0;       // throw the surface was designed for: wall at z = -D (z = +D when reflective)
    bool reflective = false;          // a first-surface mirror rather than a lens

    double widthMm() const { return nx * pixel_mm; }
    double heightMm() const { return ny * pixel_mm; }
    float& at(int i, int j) { return thickness_mm[static_cast<std::size_t>(j) * nx + i]; }
    float at(int i, int j) const { return thickness_mm[static_cast<std::size_t>(j) * nx + i]; }
    Eigen::Vector2d sampleMm(int i, int j) const {
        return origin_mm + Eigen::Vector2d((i + 0.5) * pixel_mm, (j + 0.5) * pixel_mm);
    }
};

// A flat slab of thickness t over [origin, origin + (nx, ny) * pixel].
Surface makeSlab(int nx, int ny, double pixel_mm, double t_mm, Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero());

// T and its gradient (dT/dx, dT/dy) at (x, y), from the bilinear interpolant
// of the samples; between the outermost sample centres and the footprint's
// edge, the edge cells' bilinear patches continue (linear extrapolation).
struct SurfaceSample {
    double t_mm;
    Eigen::Vector2d gradient;
};
SurfaceSample sampleSurface(const Surface& s, double x_mm, double y_mm);

// An origin farther than this (10 m) from the optical axis is a broken file,
// not a lens: nothing mills there, and arithmetic on such positions overflows.
inline constexpr double kMaxSurfaceOriginMm = 1e4;

// Throws InputError naming `what` for a surface that cannot be a lens: no
// samples, a sample count that disagrees with the data, a non-finite or
// negative thickness (the message gives the first bad sample), a pitch <= 0,
// an index of refraction <= 1, a distance <= 0, a base thickness < 0 or not
// finite, or an origin_mm not within kMaxSurfaceOriginMm.
void checkSurface(const Surface& s, const std::string& what);

// Files: SURFACE.pfm (float32 T in mm, rows bottom to top), SURFACE.json (the
// sidecar: width_mm, height_mm, pixel_mm, frame, base_thickness_mm, ior,
// distance_mm, origin_mm, reflective) and, on writing, SURFACE.png (a 16-bit
// preview, thin black to thick white). Reading checks that sidecar and PFM agree.
std::filesystem::path sidecarPath(const std::filesystem::path& pfm);
std::filesystem::path previewPath(const std::filesystem::path& pfm);
void writeSurface(const std::filesystem::path& pfm, const Surface& surface);
Surface readSurface(const std::filesystem::path& pfm);

}  // namespace caustic
