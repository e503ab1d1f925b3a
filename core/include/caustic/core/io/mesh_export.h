#pragma once
// The lens as a closed triangle solid in mm, in the optics frame (docs/architecture.md
// "Units and frames" and "Files"): the flat face (z = 0, normal +z), the
// milled face (z = -T(x, y)) and four vertical side walls, every normal
// pointing out of the glass. Written through OpenMesh as binary STL (the
// default), OBJ or PLY.
//
// The milled face is never a triangle pair per surface pixel (40 M triangles
// for the paper's lens): it is resampled on its own grid, 0.1 mm by default,
// two triangles a cell, and the largest vertical gap between the mesh and the
// surface's samples is measured and reported. The flat face is a fan of thin
// triangles from one centre vertex to the boundary, so that it shares exactly
// the side walls' boundary vertices and the solid is watertight.
//
// A mirror (Surface::reflective) gets the same solid, z from 0 down to -T: its
// milled face is the mirror. OpenMesh stays behind this header.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "caustic/core/lens/surface.h"

namespace caustic {

enum class MeshFormat { Stl, Obj, Ply };

// "stl", "obj", "ply" (any case); InputError naming the value otherwise.
MeshFormat parseMeshFormat(const std::string& name);
std::string toString(MeshFormat format);

struct MeshOptions {
    // Spacing of the milled face's vertex grid, mm. Along each axis the step
    // used is the footprint divided by ceil(footprint / grid_mm), never more
    // than grid_mm, so that vertices land on the edges of the footprint.
    double grid_mm = 0.1;
    // The file format; empty: from the file's extension (.stl, .obj or .ply).
    std::optional<MeshFormat> format;
    // STL and PLY as binary (little-endian) rather than text; OBJ is always text.
    bool binary = true;
    // A grid that would need more triangles than this is refused (InputError):
    // 40 M triangles is 2 GB of binary STL.
    std::int64_t max_triangles = 40'000'000;
};

// A triangle soup over shared vertices: mm, optics frame; each triangle's
// vertices run counter-clockwise seen from outside the solid.
struct TriangleMesh {
    std::vector<Eigen::Vector3f> vertices;
    std::vector<std::array<std::int32_t, 3>> triangles;
};

struct MeshReport {
    int grid_nx = 0, grid_ny = 0;         // cells of the milled face's grid
    double step_x_mm = 0, step_y_mm = 0;  // their size
    std::int64_t vertices = 0, triangles = 0;
    std::int64_t milled_triangles = 0, wall_triangles = 0, flat_triangles = 0;
    // Measured over every sample of the surface: |z_mesh(x, y) - (-T)| at the
    // sample's (x, y), on the mesh's float vertices as written.
    double max_deviation_mm = 0;
    Eigen::Vector2d max_deviation_at_mm = Eigen::Vector2d::Zero();  // where the largest gap is
    double rms_deviation_mm = 0;
    double volume_mm3 = 0;  // of the mesh (divergence theorem)
    Eigen::Vector3d min_mm = Eigen::Vector3d::Zero(), max_mm = Eigen::Vector3d::Zero();  // bounding box
    double seconds = 0;  // meshing and measuring (not writing)
};

struct SurfaceMesh {
    TriangleMesh mesh;
    MeshReport report;
};

// The closed solid of `surface` (checked with checkSurface; InputError also for
// a grid step <= 0, a grid that exceeds max_triangles, or a thickness <= 0
// anywhere on the grid, where the solid would be pinched or inside out).
SurfaceMesh meshSurface(const Surface& surface, const MeshOptions& options = {});

// The format `path` is written in: options' if given (InputError if the path's
// extension names a different mesh format), else from the extension
// (InputError naming the path for anything but .stl, .obj, .ply).
MeshFormat meshFormatFor(const std::filesystem::path& path, const std::optional<MeshFormat>& format);

// Writes the mesh through OpenMesh's writers, atomically (temporary name, then
// rename; the parent directory is created if missing). InputError naming the
// path if it cannot be written.
void writeMesh(const std::filesystem::path& path, const TriangleMesh& mesh, MeshFormat format, bool binary = true);

// meshSurface, then writeMesh. The path and format are checked before any
// work; nothing is written on error.
MeshReport exportMesh(const Surface& surface, const std::filesystem::path& path, const MeshOptions& options = {});

// Reads an STL, OBJ or PLY file through OpenMesh (format from the extension;
// STL's repeated corners merged into shared vertices). InputError naming the
// path for a missing or unreadable file.
TriangleMesh readMesh(const std::filesystem::path& path);

// Signed volume by the divergence theorem: sum over triangles of
// a . (b x c) / 6, in double; positive for a closed solid with outward normals.
double meshVolumeMm3(const TriangleMesh& mesh);

// The report as JSON: {"grid": {...}, "vertices", "triangles", "deviation_mm": {...}, ...}.
nlohmann::json toJson(const MeshReport& report);

}  // namespace caustic
