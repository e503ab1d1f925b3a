#include "caustic/core/io/mesh_export.h"

// OpenMesh's IO header must come before its mesh kernels.
#include <spdlog/spdlog.h>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <Eigen/Geometry>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"

namespace caustic {
namespace {

using OMesh = OpenMesh::TriMesh_ArrayKernelT<>;

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// OpenMesh reports through its own streams (to stdout and stderr); failures
// reach the caller here as return values, turned into one-line errors.
void silenceOpenMesh() {
    static const bool once = [] {
        omlog().disable();
        omout().disable();
        omerr().disable();
        return true;
    }();
    (void)once;
}

std::optional<MeshFormat> formatOfExtension(const std::filesystem::path& path) {
    const std::string ext = lower(path.extension().string());
    if (ext == ".stl") return MeshFormat::Stl;
    if (ext == ".obj") return MeshFormat::Obj;
    if (ext == ".ply") return MeshFormat::Ply;
    return std::nullopt;
}

// Cells along a side of `length` mm with steps of at most `grid_mm` (a length
// that is a whole number of grid steps, to rounding, keeps exactly that many).
double cellCount(double length, double grid_mm) {
    const double q = length / grid_mm, n = std::round(q);
    const double c = std::abs(q - n) <= 1e-9 * std::max(1.0, q) ? n : std::ceil(q);
    return std::max(1.0, c);
}

}  // namespace

MeshFormat parseMeshFormat(const std::string& name) {
    const std::string n = lower(name);
    if (n == "stl") return MeshFormat::Stl;
    if (n == "obj") return MeshFormat::Obj;
    if (n == "ply") return MeshFormat::Ply;
    throw InputError("mesh format must be stl, obj or ply, got '" + name + "'");
}

std::string toString(MeshFormat format) {
    switch (format) {
        case MeshFormat::Stl:
            return "stl";
        case MeshFormat::Obj:
            return "obj";
        case MeshFormat::Ply:
            return "ply";
    }
    return "?";
}

MeshFormat meshFormatFor(const std::filesystem::path& path, const std::optional<MeshFormat>& format) {
    const std::optional<MeshFormat> by_name = formatOfExtension(path);
    if (format) {
        if (by_name && *by_name != *format)
            throw InputError(path.string() + ": the name says " + toString(*by_name) + " but the format asked for is " +
                             toString(*format));
        return *format;
    }
    if (!by_name)
        throw InputError(path.string() + ": unknown mesh format '" + path.extension().string() +
                         "'; name it .stl, .obj or .ply (or give the format)");
    return *by_name;
}

SurfaceMesh meshSurface(const Surface& s, const MeshOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    checkSurface(s, "mesh");
    if (!(o.grid_mm > 0.0) || !std::isfinite(o.grid_mm))
        throw InputError("mesh grid_mm must be a positive number of mm, got " + general(o.grid_mm));
    const double W = s.widthMm(), H = s.heightMm();
    const double cx = cellCount(W, o.grid_mm), cy = cellCount(H, o.grid_mm);
    const double wanted = 2.0 * cx * cy + 6.0 * (cx + cy);
    if (wanted > static_cast<double>(o.max_triangles) || cx > 1e8 || cy > 1e8)
        throw InputError("mesh grid_mm " + general(o.grid_mm) + " over " + general(W) + " x " + general(H) +
                         " mm needs " + general(wanted) + " triangles, more than the limit of " +
                         std::to_string(o.max_triangles));
    const int nx = static_cast<int>(cx), ny = static_cast<int>(cy);
    const double sx = W / nx, sy = H / ny, x0 = s.origin_mm.x(), y0 = s.origin_mm.y();
    const int vx = nx + 1;  // vertices per grid row
    auto node = [vx](int k, int j) { return static_cast<std::int32_t>(j * vx + k); };
    auto nodeX = [&](int k) { return k == nx ? x0 + W : x0 + k * sx; };
    auto nodeY = [&](int j) { return j == ny ? y0 + H : y0 + j * sy; };

    SurfaceMesh out;
    TriangleMesh& m = out.mesh;
    const std::size_t grid_vertices = static_cast<std::size_t>(vx) * (ny + 1);
    const std::size_t boundary = 2 * (static_cast<std::size_t>(nx) + ny);
    m.vertices.resize(grid_vertices + boundary + 1);

    // The milled face: T from the surface's interpolant at every grid node.
#pragma omp parallel for schedule(static)
    for (int j = 0; j <= ny; ++j)
        for (int k = 0; k <= nx; ++k) {
            const double x = nodeX(k), y = nodeY(j);
            const float t = static_cast<float>(sampleSurface(s, x, y).t_mm);
            m.vertices[node(k, j)] = Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y), -t);
        }
    for (int j = 0; j <= ny; ++j)
        for (int k = 0; k <= nx; ++k) {
            const float t = -m.vertices[node(k, j)].z();
            if (!(t > 0.0f)) {
                std::ostringstream msg;
                msg << "mesh: thickness " << t << " mm at (" << nodeX(k) << ", " << nodeY(j)
                    << ") mm; a closed solid needs glass everywhere (T > 0)";
                throw InputError(msg.str());
            }
        }

    // Each cell's diagonal: the one whose midpoint is nearer the surface at
    // the cell's centre (true: corner 00 to corner 11).
    std::vector<std::uint8_t> diag00(static_cast<std::size_t>(nx) * ny);
#pragma omp parallel for schedule(static)
    for (int j = 0; j < ny; ++j)
        for (int k = 0; k < nx; ++k) {
            const double tc = sampleSurface(s, x0 + (k + 0.5) * sx, y0 + (j + 0.5) * sy).t_mm;
            const double a = -0.5 * (double(m.vertices[node(k, j)].z()) + m.vertices[node(k + 1, j + 1)].z());
            const double b = -0.5 * (double(m.vertices[node(k + 1, j)].z()) + m.vertices[node(k, j + 1)].z());
            diag00[static_cast<std::size_t>(j) * nx + k] = std::abs(a - tc) <= std::abs(b - tc);
        }

    m.triangles.reserve(static_cast<std::size_t>(wanted));
    // Milled face, normals down (clockwise seen from +z).
    for (int j = 0; j < ny; ++j)
        for (int k = 0; k < nx; ++k) {
            const std::int32_t v00 = node(k, j), v10 = node(k + 1, j), v01 = node(k, j + 1), v11 = node(k + 1, j + 1);
            if (diag00[static_cast<std::size_t>(j) * nx + k]) {
                m.triangles.push_back({v00, v11, v10});
                m.triangles.push_back({v00, v01, v11});
            } else {
                m.triangles.push_back({v00, v01, v10});
                m.triangles.push_back({v10, v01, v11});
            }
        }
    out.report.milled_triangles = static_cast<std::int64_t>(m.triangles.size());

    // The boundary loop, counter-clockwise seen from +z, from corner (0, 0).
    std::vector<std::int32_t> loop;
    loop.reserve(boundary);
    for (int k = 0; k < nx; ++k) loop.push_back(node(k, 0));
    for (int j = 0; j < ny; ++j) loop.push_back(node(nx, j));
    for (int k = nx; k > 0; --k) loop.push_back(node(k, ny));
    for (int j = ny; j > 0; --j) loop.push_back(node(0, j));
    assert(loop.size() == boundary);
    // The flat face's vertices above the loop's, and its centre.
    const auto flat = [&](std::size_t b) { return static_cast<std::int32_t>(grid_vertices + b); };
    for (std::size_t b = 0; b < boundary; ++b) {
        const Eigen::Vector3f& p = m.vertices[loop[b]];
        m.vertices[flat(b)] = Eigen::Vector3f(p.x(), p.y(), 0.0f);
    }
    const auto centre = static_cast<std::int32_t>(grid_vertices + boundary);
    m.vertices[centre] = Eigen::Vector3f(static_cast<float>(x0 + 0.5 * W), static_cast<float>(y0 + 0.5 * H), 0.0f);

    // Side walls: a vertical quad under each boundary edge, normals outward.
    for (std::size_t b = 0; b < boundary; ++b) {
        const std::size_t c = (b + 1) % boundary;
        m.triangles.push_back({flat(b), loop[b], loop[c]});
        m.triangles.push_back({flat(b), loop[c], flat(c)});
    }
    out.report.wall_triangles = static_cast<std::int64_t>(boundary) * 2;
    // Flat face: a fan from the centre, normals up.
    for (std::size_t b = 0; b < boundary; ++b) m.triangles.push_back({centre, flat(b), flat((b + 1) % boundary)});
    out.report.flat_triangles = static_cast<std::int64_t>(boundary);
    assert(m.triangles.size() == static_cast<std::size_t>(wanted));

    // The gap between the mesh and every sample, on the float vertices.
    std::vector<double> row_max(s.ny, 0.0), row_sq(s.ny, 0.0);
    std::vector<int> row_arg(s.ny, 0);
#pragma omp parallel for schedule(static)
    for (int j = 0; j < s.ny; ++j) {
        const double ys = y0 + (j + 0.5) * s.pixel_mm;
        const int cj = std::clamp(static_cast<int>(std::floor((ys - y0) / sy)), 0, ny - 1);
        const double fv = std::clamp((ys - nodeY(cj)) / sy, 0.0, 1.0);
        double worst = -1.0, sq = 0.0;
        int arg = 0;
        for (int i = 0; i < s.nx; ++i) {
            const double xs = x0 + (i + 0.5) * s.pixel_mm;
            const int ck = std::clamp(static_cast<int>(std::floor((xs - x0) / sx)), 0, nx - 1);
            const double fu = std::clamp((xs - nodeX(ck)) / sx, 0.0, 1.0);
            const double z00 = m.vertices[node(ck, cj)].z(), z10 = m.vertices[node(ck + 1, cj)].z();
            const double z01 = m.vertices[node(ck, cj + 1)].z(), z11 = m.vertices[node(ck + 1, cj + 1)].z();
            double z;
            if (diag00[static_cast<std::size_t>(cj) * nx + ck])
                z = fu >= fv ? z00 + fu * (z10 - z00) + fv * (z11 - z10) : z00 + fv * (z01 - z00) + fu * (z11 - z01);
            else
                z = fu + fv <= 1.0 ? z00 + fu * (z10 - z00) + fv * (z01 - z00)
                                   : z11 + (1.0 - fu) * (z01 - z11) + (1.0 - fv) * (z10 - z11);
            const double d = std::abs(z + static_cast<double>(s.at(i, j)));
            sq += d * d;
            if (d > worst) worst = d, arg = i;
        }
        row_max[j] = worst;
        row_sq[j] = sq;
        row_arg[j] = arg;
    }
    MeshReport& r = out.report;
    double sq = 0.0;
    int worst_row = 0;
    for (int j = 0; j < s.ny; ++j) {
        sq += row_sq[j];
        if (row_max[j] > row_max[worst_row]) worst_row = j;
    }
    r.max_deviation_mm = row_max[worst_row];
    r.max_deviation_at_mm = s.sampleMm(row_arg[worst_row], worst_row);
    r.rms_deviation_mm = std::sqrt(sq / (static_cast<double>(s.nx) * s.ny));

    r.grid_nx = nx;
    r.grid_ny = ny;
    r.step_x_mm = sx;
    r.step_y_mm = sy;
    r.vertices = static_cast<std::int64_t>(m.vertices.size());
    r.triangles = static_cast<std::int64_t>(m.triangles.size());
    Eigen::Vector3f lo = m.vertices[0], hi = m.vertices[0];
    for (const auto& v : m.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    r.min_mm = lo.cast<double>();
    r.max_mm = hi.cast<double>();
    r.volume_mm3 = meshVolumeMm3(m);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    spdlog::debug(
        "mesh: {} x {} cells of {:.4f} x {:.4f} mm, {} triangles, {} vertices, max deviation {:.2e} mm at "
        "({:.3f}, {:.3f}) mm, rms {:.2e} mm, volume {:.3f} mm^3, {:.2f} s",
        nx, ny, sx, sy, r.triangles, r.vertices, r.max_deviation_mm, r.max_deviation_at_mm.x(),
        r.max_deviation_at_mm.y(), r.rms_deviation_mm, r.volume_mm3, r.seconds);
    return out;
}

double meshVolumeMm3(const TriangleMesh& mesh) {
    if (mesh.vertices.empty()) return 0.0;
    // About the bounding box's centre: the same volume for a closed mesh, with
    // smaller terms to sum.
    Eigen::Vector3f lo = mesh.vertices[0], hi = mesh.vertices[0];
    for (const auto& v : mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    const Eigen::Vector3d c = 0.5 * (lo.cast<double>() + hi.cast<double>());
    double six = 0.0;
    for (const auto& t : mesh.triangles) {
        const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>() - c, b = mesh.vertices[t[1]].cast<double>() - c,
                              d = mesh.vertices[t[2]].cast<double>() - c;
        six += a.dot(b.cross(d));
    }
    return six / 6.0;
}

void writeMesh(const std::filesystem::path& path, const TriangleMesh& mesh, MeshFormat format, bool binary) {
    silenceOpenMesh();
    OMesh om;
    om.reserve(mesh.vertices.size(), mesh.triangles.size() * 3 / 2 + 1, mesh.triangles.size());
    for (const auto& v : mesh.vertices) om.add_vertex(OMesh::Point(v.x(), v.y(), v.z()));
    const auto n = static_cast<std::int64_t>(mesh.vertices.size());
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
        const auto& t = mesh.triangles[f];
        for (std::int32_t v : t)
            if (v < 0 || v >= n)
                throw std::invalid_argument("writeMesh: triangle " + std::to_string(f) + " names vertex " +
                                            std::to_string(v) + " of " + std::to_string(n));
        const auto fh = om.add_face(OMesh::VertexHandle(t[0]), OMesh::VertexHandle(t[1]), OMesh::VertexHandle(t[2]));
        if (!fh.is_valid())
            throw std::invalid_argument("writeMesh: triangle " + std::to_string(f) +
                                        " makes the mesh non-manifold; OpenMesh cannot hold it");
    }
    OpenMesh::IO::Options opt;
    if (binary && format != MeshFormat::Obj) opt += OpenMesh::IO::Options::Binary;
    if (binary && format == MeshFormat::Ply) opt += OpenMesh::IO::Options::LSB;
    std::string ext = ".";  // built in steps: GCC 12 warns falsely (-Wrestrict) on "." + ...
    ext += toString(format);
    // 9 significant digits in the text formats: every float exactly.
    writeStreamAtomically(path, [&](std::ostream& os) { return OpenMesh::IO::write_mesh(om, os, ext, opt, 9); });
}

MeshReport exportMesh(const Surface& surface, const std::filesystem::path& path, const MeshOptions& options) {
    const MeshFormat format = meshFormatFor(path, options.format);
    const SurfaceMesh sm = meshSurface(surface, options);
    const auto t0 = std::chrono::steady_clock::now();
    writeMesh(path, sm.mesh, format, options.binary);
    spdlog::debug("mesh: wrote {} ({}) in {:.2f} s", path.string(), toString(format),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return sm.report;
}

TriangleMesh readMesh(const std::filesystem::path& path) {
    silenceOpenMesh();
    if (!formatOfExtension(path))
        throw InputError(path.string() + ": unknown mesh format '" + path.extension().string() +
                         "'; expected .stl, .obj or .ply");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path.string() + ": no such mesh file");
    OMesh om;
    OpenMesh::IO::Options opt;
    if (!OpenMesh::IO::read_mesh(om, path.string(), opt)) throw InputError(path.string() + ": cannot read the mesh");
    TriangleMesh m;
    m.vertices.reserve(om.n_vertices());
    for (const auto vh : om.vertices()) {
        const auto& p = om.point(vh);
        m.vertices.emplace_back(p[0], p[1], p[2]);
    }
    m.triangles.reserve(om.n_faces());
    for (const auto fh : om.faces()) {
        std::array<std::int32_t, 3> t{};
        int k = 0;
        for (const auto vh : om.fv_range(fh)) {
            if (k == 3) throw InputError(path.string() + ": face " + std::to_string(fh.idx()) + " is not a triangle");
            t[k++] = vh.idx();
        }
        if (k != 3) throw InputError(path.string() + ": face " + std::to_string(fh.idx()) + " is not a triangle");
        m.triangles.push_back(t);
    }
    return m;
}

nlohmann::json toJson(const MeshReport& r) {
    return {
        {"grid", {{"nx", r.grid_nx}, {"ny", r.grid_ny}, {"step_mm", {r.step_x_mm, r.step_y_mm}}}},
        {"vertices", r.vertices},
        {"triangles", r.triangles},
        {"triangles_by_face",
         {{"milled", r.milled_triangles}, {"walls", r.wall_triangles}, {"flat", r.flat_triangles}}},
        {"deviation_mm",
         {{"max", r.max_deviation_mm},
          {"max_at_mm", {r.max_deviation_at_mm.x(), r.max_deviation_at_mm.y()}},
          {"rms", r.rms_deviation_mm},
          {"measured", "vertical gap between the mesh and every surface sample"}}},
        {"volume_mm3", r.volume_mm3},
        {"bounds_mm",
         {{"min", {r.min_mm.x(), r.min_mm.y(), r.min_mm.z()}}, {"max", {r.max_mm.x(), r.max_mm.y(), r.max_mm.z()}}}},
        {"seconds", r.seconds}};
}

}  // namespace caustic
