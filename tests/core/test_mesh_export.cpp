// The mesh export: a closed, consistently oriented solid (every directed edge
// once, its reverse once, Euler characteristic 2), whose volume is the
// integral of T (a slab, a tilted plane, a smooth bump, in closed form, within
// a bound derived from the pixel and the grid), whose reported deviation is
// the measured one (a known spike, an independent brute-force search), and
// whose files OpenMesh reads back the same. Bad input writes nothing.

#include "caustic/core/io/mesh_export.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <functional>
#include <numbers>
#include <unordered_map>

#include "caustic/core/util/error.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::TempDir;

// T sampled at the pixel centres of nx x ny pixels of p mm from `origin`.
Surface sampled(int nx, int ny, double p, Eigen::Vector2d origin, const std::function<double(double, double)>& t) {
    Surface s = makeSlab(nx, ny, p, 0.0, origin);
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const Eigen::Vector2d c = s.sampleMm(i, j);
            s.at(i, j) = static_cast<float>(t(c.x(), c.y()));
        }
    return s;
}

struct Topology {
    bool each_directed_edge_once = true;  // no edge used twice in the same direction
    bool every_edge_paired = true;        // every directed edge's reverse is there: each edge in two faces
    bool no_degenerate = true;            // three distinct vertices, non-zero area
    std::int64_t vertices_used = 0, edges = 0, faces = 0;
    std::int64_t euler() const { return vertices_used - edges + faces; }
};

Topology topology(const TriangleMesh& m) {
    Topology t;
    std::unordered_map<std::uint64_t, int> directed;
    std::vector<char> used(m.vertices.size(), 0);
    auto key = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; };
    for (const auto& tri : m.triangles) {
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) t.no_degenerate = false;
        const Eigen::Vector3d a = m.vertices[tri[0]].cast<double>(), b = m.vertices[tri[1]].cast<double>(),
                              c = m.vertices[tri[2]].cast<double>();
        if ((b - a).cross(c - a).norm() < 1e-12) t.no_degenerate = false;
        for (int k = 0; k < 3; ++k) {
            used[tri[k]] = 1;
            if (++directed[key(tri[k], tri[(k + 1) % 3])] > 1) t.each_directed_edge_once = false;
        }
    }
    for (const auto& [k, n] : directed)
        if (!directed.count((k << 32) | (k >> 32))) t.every_edge_paired = false;
    for (char u : used) t.vertices_used += u;
    t.edges = static_cast<std::int64_t>(directed.size()) / 2;
    t.faces = static_cast<std::int64_t>(m.triangles.size());
    return t;
}

void expectClosedSolid(const TriangleMesh& m) {
    const Topology t = topology(m);
    EXPECT_TRUE(t.each_directed_edge_once);
    EXPECT_TRUE(t.every_edge_paired);
    EXPECT_TRUE(t.no_degenerate);
    EXPECT_EQ(t.vertices_used, static_cast<std::int64_t>(m.vertices.size()));
    EXPECT_EQ(t.euler(), 2);
    EXPECT_GT(meshVolumeMm3(m), 0.0);  // consistently oriented and outward
}

MeshOptions onGrid(double grid_mm, std::optional<MeshFormat> format = std::nullopt) {
    MeshOptions o;
    o.grid_mm = grid_mm;
    o.format = format;
    return o;
}

std::int64_t expectedTriangles(int nx, int ny) { return 2LL * nx * ny + 6LL * (nx + ny); }

TEST(MeshExport, SlabIsAClosedBoxOfTheRightVolume) {
    const Surface s = makeSlab(50, 40, 0.1, 3.0);
    const SurfaceMesh sm = meshSurface(s);  // the default 0.1 mm grid
    expectClosedSolid(sm.mesh);
    EXPECT_EQ(sm.report.grid_nx, 50);
    EXPECT_EQ(sm.report.grid_ny, 40);
    EXPECT_EQ(sm.report.triangles, expectedTriangles(50, 40));
    EXPECT_EQ(sm.report.milled_triangles + sm.report.wall_triangles + sm.report.flat_triangles, sm.report.triangles);
    EXPECT_EQ(sm.report.flat_triangles, 2 * (50 + 40));  // the flat face is a fan, not a grid
    EXPECT_NEAR(sm.report.volume_mm3, 5.0 * 4.0 * 3.0, 1e-5 * 60.0);
    EXPECT_NEAR(sm.report.volume_mm3, meshVolumeMm3(sm.mesh), 1e-9);
    EXPECT_LT(sm.report.max_deviation_mm, 1e-6);
    EXPECT_NEAR(sm.report.min_mm.x(), 0.0, 1e-6);
    EXPECT_NEAR(sm.report.max_mm.x(), 5.0, 1e-6);
    EXPECT_NEAR(sm.report.max_mm.y(), 4.0, 1e-6);
    EXPECT_NEAR(sm.report.min_mm.z(), -3.0, 1e-6);
    EXPECT_NEAR(sm.report.max_mm.z(), 0.0, 1e-6);
}

TEST(MeshExport, NormalsPointOutOfTheGlass) {
    const SurfaceMesh sm = meshSurface(makeSlab(10, 10, 0.5, 2.0), onGrid(1.0));
    int up = 0, down = 0, side = 0;
    for (const auto& t : sm.mesh.triangles) {
        const Eigen::Vector3f a = sm.mesh.vertices[t[0]], b = sm.mesh.vertices[t[1]], c = sm.mesh.vertices[t[2]];
        const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
        const Eigen::Vector3f centroid = (a + b + c) / 3.0f;
        if (centroid.z() == 0.0f)
            up += n.z() > 0.999f;  // the flat face
        else if (std::abs(centroid.z() + 2.0f) < 1e-6f)
            down += n.z() < -0.999f;  // the milled face
        else {                        // the walls: outward from the centre
            const Eigen::Vector2f out = centroid.head<2>() - Eigen::Vector2f(2.5f, 2.5f);
            side += std::abs(n.z()) < 1e-6f && n.head<2>().dot(out) > 0.0f;
        }
    }
    EXPECT_EQ(up, 2 * (5 + 5));
    EXPECT_EQ(down, 2 * 5 * 5);
    EXPECT_EQ(side, 4 * 5 * 2);
}

// A plane is reproduced exactly by the samples' interpolant (extrapolated to
// the edges) and by the grid: the volume is W H T(centre) to float rounding,
// on a grid that does not divide the footprint.
TEST(MeshExport, TiltedPlaneVolumeIsExact) {
    const Eigen::Vector2d o(-3.7, 12.2);
    const int nx = 123, ny = 77;
    const double p = 0.05, W = nx * p, H = ny * p;
    auto t = [&](double x, double y) { return 1.5 + 0.2 * (x - o.x()) - 0.1 * (y - o.y()); };
    const Surface s = sampled(nx, ny, p, o, t);
    const SurfaceMesh sm = meshSurface(s, onGrid(0.13));
    expectClosedSolid(sm.mesh);
    EXPECT_EQ(sm.report.grid_nx, 48);  // ceil(6.15 / 0.13)
    EXPECT_EQ(sm.report.grid_ny, 30);  // ceil(3.85 / 0.13)
    EXPECT_NEAR(sm.report.step_x_mm, W / 48, 1e-12);
    EXPECT_LE(sm.report.step_x_mm, 0.13);
    EXPECT_EQ(sm.report.triangles, expectedTriangles(48, 30));
    const double exact = W * H * t(o.x() + W / 2, o.y() + H / 2);
    EXPECT_NEAR(sm.report.volume_mm3, exact, 1e-5 * exact);
    EXPECT_LT(sm.report.max_deviation_mm, 2e-6);
    EXPECT_NEAR(sm.report.min_mm.x(), o.x(), 1e-5);
    EXPECT_NEAR(sm.report.max_mm.y(), o.y() + H, 1e-5);
    EXPECT_NEAR(sm.report.min_mm.z(), -t(o.x() + W, o.y()), 1e-5);
}

// T = b + A sin^2(pi x / W) sin^2(pi y / H): integral W H (b + A / 4). The
// mesh interpolates the samples' bilinear interpolant (error at most 3 p^2 M / 4,
// allowing for the half-pixel extrapolated rim) linearly on right triangles of
// legs g (at most g^2 M / 4 more), M bounding the second directional derivative.
struct Bump {
    double W, H, b = 2.0, A = 1.0;
    double operator()(double x, double y) const {
        const double sx = std::sin(std::numbers::pi * x / W), sy = std::sin(std::numbers::pi * y / H);
        return b + A * sx * sx * sy * sy;
    }
    double integral() const { return W * H * (b + A / 4); }
    double secondDerivativeBound() const {
        const double pi2 = std::numbers::pi * std::numbers::pi;
        return 2 * pi2 * A / (W * W) + 2 * pi2 * A / (H * H) + 2 * pi2 * A / (W * H);
    }
    double deviationBound(double p, double g) const { return (3 * p * p + g * g) / 4 * secondDerivativeBound(); }
};

TEST(MeshExport, SmoothBumpVolumeIsTheIntegralOfT) {
    const Bump bump{20.0, 16.0};
    const double p = 0.05, g = 0.2;
    const Surface s = sampled(400, 320, p, Eigen::Vector2d::Zero(), bump);
    const SurfaceMesh sm = meshSurface(s, onGrid(g));
    expectClosedSolid(sm.mesh);
    EXPECT_EQ(sm.report.triangles, expectedTriangles(100, 80));
    const double bound = bump.deviationBound(p, g);
    EXPECT_NEAR(sm.report.volume_mm3, bump.integral(), bound * 20.0 * 16.0);
    // The samples themselves are within the pointwise bound (and the gap is real).
    EXPECT_LE(sm.report.max_deviation_mm, bound);
    EXPECT_GT(sm.report.max_deviation_mm, 1e-5);
    EXPECT_LE(sm.report.rms_deviation_mm, sm.report.max_deviation_mm);
    // A coarser grid deviates more.
    const SurfaceMesh coarse = meshSurface(s, onGrid(0.8));
    expectClosedSolid(coarse.mesh);
    EXPECT_GT(coarse.report.max_deviation_mm, 4.0 * sm.report.max_deviation_mm);
    EXPECT_LE(coarse.report.max_deviation_mm, bump.deviationBound(p, 0.8));
    EXPECT_NEAR(coarse.report.volume_mm3, bump.integral(), bump.deviationBound(p, 0.8) * 20.0 * 16.0);
}

// One sample raised by h, more than a pixel from every grid node: the grid
// never sees it, so the mesh is flat and the largest gap is h, at that sample.
TEST(MeshExport, DeviationOfASpikeTheGridMisses) {
    Surface s = makeSlab(100, 100, 0.1, 1.0);
    s.at(22, 22) = 1.3f;
    const SurfaceMesh sm = meshSurface(s, onGrid(0.5));
    expectClosedSolid(sm.mesh);
    EXPECT_NEAR(sm.report.max_deviation_mm, 0.3, 1e-6);
    EXPECT_NEAR(sm.report.max_deviation_at_mm.x(), 2.25, 1e-12);
    EXPECT_NEAR(sm.report.max_deviation_at_mm.y(), 2.25, 1e-12);
    EXPECT_NEAR(sm.report.rms_deviation_mm, 0.3 / 100.0, 1e-7);
    EXPECT_NEAR(sm.report.volume_mm3, 100.0, 1e-4);
    // On the native grid the mesh passes through the pixel corners, where the
    // interpolant averages the spike with its neighbours: a quarter of it remains.
    const SurfaceMesh fine = meshSurface(s, onGrid(0.1));
    EXPECT_NEAR(fine.report.max_deviation_mm, 0.3 * 0.75, 1e-6);
}

// The reported deviation against an independent search: every sample located
// in the milled triangles by barycentric coordinates, brute force.
TEST(MeshExport, DeviationMatchesABruteForceSearch) {
    const Bump bump{6.0, 5.0, 1.0, 0.8};
    const Surface s = sampled(60, 50, 0.1, Eigen::Vector2d(1.0, -2.0),
                              [&](double x, double y) { return bump(x - 1.0, y + 2.0) + 0.05 * (x - 1.0); });
    const SurfaceMesh sm = meshSurface(s, onGrid(0.45));
    const TriangleMesh& m = sm.mesh;
    double worst = 0.0, sq = 0.0;
    std::vector<double> gaps(static_cast<std::size_t>(s.nx) * s.ny, -1.0);
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) {
            const Eigen::Vector2d q = s.sampleMm(i, j);
            bool found = false;
            for (std::int64_t f = 0; f < sm.report.milled_triangles && !found; ++f) {
                const auto& t = m.triangles[f];
                const Eigen::Vector3d a = m.vertices[t[0]].cast<double>(), b = m.vertices[t[1]].cast<double>(),
                                      c = m.vertices[t[2]].cast<double>();
                const Eigen::Vector2d e1 = (b - a).head<2>(), e2 = (c - a).head<2>(), d = q - a.head<2>();
                const double det = e1.x() * e2.y() - e1.y() * e2.x();
                const double u = (d.x() * e2.y() - d.y() * e2.x()) / det, v = (e1.x() * d.y() - e1.y() * d.x()) / det;
                if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
                const double z = a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z());
                const double gap = std::abs(z + s.at(i, j));
                sq += gap * gap;
                worst = std::max(worst, gap);
                gaps[static_cast<std::size_t>(j) * s.nx + i] = gap;
                found = true;
            }
            ASSERT_TRUE(found) << "sample " << i << ", " << j << " is under no milled triangle";
        }
    EXPECT_NEAR(sm.report.max_deviation_mm, worst, 1e-6);
    // Where it says: a sample centre whose gap is the largest (near-ties may
    // fall either way by float rounding).
    const double fi = (sm.report.max_deviation_at_mm.x() - s.origin_mm.x()) / s.pixel_mm - 0.5;
    const double fj = (sm.report.max_deviation_at_mm.y() - s.origin_mm.y()) / s.pixel_mm - 0.5;
    EXPECT_NEAR(fi, std::round(fi), 1e-9);
    EXPECT_NEAR(fj, std::round(fj), 1e-9);
    EXPECT_NEAR(gaps[static_cast<std::size_t>(std::lround(fj)) * s.nx + std::lround(fi)], worst, 1e-6);
    EXPECT_NEAR(sm.report.rms_deviation_mm, std::sqrt(sq / (60.0 * 50.0)), 1e-7);
    EXPECT_GT(worst, 1e-4);
}

struct RoundTrip {
    std::string name;
    bool binary;
};

class MeshFiles : public ::testing::TestWithParam<RoundTrip> {};

TEST_P(MeshFiles, ReadBackHasTheSameTrianglesAndBounds) {
    TempDir dir;
    const Bump bump{8.0, 6.0};
    const Surface s = sampled(160, 120, 0.05, Eigen::Vector2d(-4.0, -3.0),
                              [&](double x, double y) { return bump(x + 4.0, y + 3.0); });
    MeshOptions o;
    o.grid_mm = 0.25;
    o.binary = GetParam().binary;
    const std::filesystem::path path = dir / GetParam().name;
    const MeshReport r = exportMesh(s, path, o);
    ASSERT_TRUE(std::filesystem::exists(path));
    EXPECT_EQ(dir.files(), std::vector<std::string>{GetParam().name});  // no temporary left behind
    if (path.extension() == ".stl" && o.binary) {
        EXPECT_EQ(std::filesystem::file_size(path), 84u + 50u * static_cast<std::uintmax_t>(r.triangles));
    }
    const TriangleMesh back = readMesh(path);
    EXPECT_EQ(static_cast<std::int64_t>(back.triangles.size()), r.triangles);
    EXPECT_EQ(static_cast<std::int64_t>(back.vertices.size()), r.vertices);
    Eigen::Vector3f lo = back.vertices[0], hi = back.vertices[0];
    for (const auto& v : back.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    EXPECT_EQ(lo.cast<double>(), r.min_mm);
    EXPECT_EQ(hi.cast<double>(), r.max_mm);
    expectClosedSolid(back);
    EXPECT_NEAR(meshVolumeMm3(back), r.volume_mm3, 1e-9 * r.volume_mm3);
    EXPECT_NEAR(r.volume_mm3, bump.integral(), bump.deviationBound(0.05, 0.25) * 48.0);
}

INSTANTIATE_TEST_SUITE_P(Formats, MeshFiles,
                         ::testing::Values(RoundTrip{"lens.stl", true}, RoundTrip{"lens.stl", false},
                                           RoundTrip{"lens.obj", false}, RoundTrip{"lens.ply", true},
                                           RoundTrip{"lens.ply", false}),
                         [](const auto& info) {
                             return info.param.name.substr(5) + (info.param.binary ? "_binary" : "_text");
                         });

TEST(MeshExport, FormatComesFromTheOptionOrTheName) {
    EXPECT_EQ(meshFormatFor("a/lens.stl", std::nullopt), MeshFormat::Stl);
    EXPECT_EQ(meshFormatFor("lens.OBJ", std::nullopt), MeshFormat::Obj);
    EXPECT_EQ(meshFormatFor("lens.ply", std::nullopt), MeshFormat::Ply);
    EXPECT_EQ(meshFormatFor("lens.bin", MeshFormat::Ply), MeshFormat::Ply);
    EXPECT_EQ(meshFormatFor("lens.stl", MeshFormat::Stl), MeshFormat::Stl);
    EXPECT_THROW(meshFormatFor("lens.xyz", std::nullopt), InputError);
    EXPECT_THROW(meshFormatFor("lens", std::nullopt), InputError);
    EXPECT_THROW(meshFormatFor("lens.obj", MeshFormat::Stl), InputError);
    EXPECT_EQ(parseMeshFormat("PLY"), MeshFormat::Ply);
    EXPECT_EQ(toString(parseMeshFormat("obj")), "obj");
    EXPECT_THROW(parseMeshFormat("step"), InputError);
}

TEST(MeshExport, BadInputWritesNothing) {
    TempDir dir;
    const Surface s = makeSlab(20, 20, 0.1, 2.0);
    auto message = [](const std::function<void()>& f) {
        try {
            f();
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("no InputError");
    };
    EXPECT_NE(message([&] { exportMesh(s, dir / "lens.xyz"); }).find("lens.xyz"), std::string::npos);
    // A parent that cannot be a directory (a file is in the way).
    test::writeBytes(dir / "file", "x");
    EXPECT_NE(message([&] { exportMesh(s, dir / "file" / "lens.stl"); }).find("lens.stl"), std::string::npos);
    EXPECT_NE(message([&] { exportMesh(s, dir / "lens.stl", onGrid(0.0)); }).find("grid_mm"), std::string::npos);
    EXPECT_NE(message([&] { exportMesh(s, dir / "lens.stl", onGrid(1e-4)); }).find("triangles"), std::string::npos);
    // No glass at all, and glass that runs out at the rim (the samples are all
    // positive, the interpolant extrapolated to the edge is not).
    EXPECT_NE(message([&] { exportMesh(makeSlab(20, 20, 0.1, 0.0), dir / "lens.stl"); }).find("thickness"),
              std::string::npos);
    const Surface thin = sampled(10, 10, 1.0, Eigen::Vector2d::Zero(), [](double x, double) { return 0.1 * x - 0.03; });
    EXPECT_NE(message([&] { exportMesh(thin, dir / "lens.stl", onGrid(1.0)); }).find("thickness"), std::string::npos);
    Surface nan = s;
    nan.at(3, 4) = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(exportMesh(nan, dir / "lens.stl"), InputError);
    EXPECT_EQ(dir.files(), std::vector<std::string>{"file"});
    // A failed export leaves an existing file as it was.
    test::writeBytes(dir / "lens.obj", "old");
    EXPECT_THROW(exportMesh(s, dir / "lens.obj", onGrid(0.1, MeshFormat::Stl)), InputError);
    EXPECT_EQ(test::readBytes(dir / "lens.obj"), "old");
    EXPECT_THROW(readMesh(dir / "missing.stl"), InputError);
    EXPECT_THROW(readMesh(dir / "file"), InputError);
    test::writeBytes(dir / "junk.ply", "this is not a ply file\n");
    EXPECT_THROW(readMesh(dir / "junk.ply"), InputError);
}

TEST(MeshExport, OneCellAndAMirrorAreSolidsToo) {
    Surface tiny = makeSlab(3, 2, 0.02, 0.7);
    tiny.reflective = true;
    const SurfaceMesh sm = meshSurface(tiny);  // 0.06 x 0.04 mm: one cell
    EXPECT_EQ(sm.report.grid_nx, 1);
    EXPECT_EQ(sm.report.grid_ny, 1);
    expectClosedSolid(sm.mesh);
    EXPECT_NEAR(sm.report.volume_mm3, 0.06 * 0.04 * 0.7, 1e-9);
}

}  // namespace
}  // namespace caustic
