// `caustic mesh` end to end: a surface file in, a closed solid out in each
// format, the report agrees with the file, and bad input is refused (exit 2,
// one line on stderr, nothing written).

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/core/io/mesh_export.h"
#include "caustic/core/lens/surface.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::runCaustic;
using test::TempDir;

using test::quoted;

// A 6 x 4 mm wedge, 2 to 2.6 mm thick, in 0.05 mm pixels.
std::filesystem::path writeWedge(const TempDir& dir) {
    Surface s = makeSlab(120, 80, 0.05, 0.0, Eigen::Vector2d(1.0, 2.0));
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) s.at(i, j) = static_cast<float>(2.0 + 0.1 * (s.sampleMm(i, j).x() - 1.0));
    s.base_thickness_mm = 2.0;
    const std::filesystem::path p = dir / "s.pfm";
    writeSurface(p, s);
    return p;
}

TEST(CliMesh, WritesAClosedSolidInEachFormat) {
    TempDir dir;
    const auto surface = writeWedge(dir);
    auto r = runCaustic("mesh " + quoted(surface) + " -o " + quoted(dir / "out" / "lens.stl") + " --grid-mm 0.2 -q " +
                            "--report " + quoted(dir / "out" / "lens.json"),
                        dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "");
    const TriangleMesh stl = readMesh(dir / "out" / "lens.stl");
    EXPECT_EQ(stl.triangles.size(), 2u * 30 * 20 + 6u * (30 + 20));
    std::ifstream in(dir / "out" / "lens.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["triangles"].get<std::size_t>(), stl.triangles.size());
    EXPECT_EQ(j["format"], "stl");
    EXPECT_NEAR(j["volume_mm3"].get<double>(), 6.0 * 4.0 * 2.3, 1e-4);
    EXPECT_NEAR(meshVolumeMm3(stl), 6.0 * 4.0 * 2.3, 1e-4);
    EXPECT_LT(j["deviation_mm"]["max"].get<double>(), 1e-5);
    EXPECT_EQ(std::filesystem::file_size(dir / "out" / "lens.stl"), 84u + 50u * stl.triangles.size());

    r = runCaustic("mesh " + quoted(surface) + " -o " + quoted(dir / "out" / "lens.obj") + " -q", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(readMesh(dir / "out" / "lens.obj").triangles.size(), 2u * 60 * 40 + 6u * (60 + 40));  // 0.1 mm default
    r = runCaustic("mesh " + quoted(surface) + " -o " + quoted(dir / "out" / "lens.ply") + " --ascii --format ply -q",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(test::readBytes(dir / "out" / "lens.ply").find("format ascii"), std::string::npos);
    EXPECT_NEAR(meshVolumeMm3(readMesh(dir / "out" / "lens.ply")), 6.0 * 4.0 * 2.3, 1e-4);
}

TEST(CliMesh, BadInputIsRefusedAndNothingIsWritten) {
    TempDir dir;
    const auto surface = writeWedge(dir);
    test::writeBytes(dir / "file", "x");
    const std::vector<std::string> before = dir.files();
    const std::string s = "mesh " + quoted(surface) + " ";
    for (const std::string& args : {s + "-o " + quoted(dir / "lens.xyz"),                     // unknown format
                                    s + "-o " + quoted(dir / "lens.stl") + " --format step",  // unknown format
                                    s + "-o " + quoted(dir / "lens.obj") + " --format stl",  // name and format disagree
                                    s + "-o " + quoted(dir / "file" / "lens.stl"),  // the directory cannot be made
                                    s + "-o " + quoted(dir / "lens.stl") + " --grid-mm 0",
                                    s + "-o " + quoted(dir / "lens.stl") + " --grid-mm -0.1",
                                    s + "-o " + quoted(dir / "lens.stl") + " --grid-mm 0.00001",  // too many triangles
                                    s + "-o " + quoted(dir / "s.pfm") + " --format stl",  // would overwrite the input
                                    s + "-o " + quoted(dir / "lens.stl") + " --report " + quoted(dir / "r.txt"),
                                    "mesh " + quoted(dir / "missing.pfm") + " -o " + quoted(dir / "lens.stl")}) {
        const auto r = runCaustic(args, dir.path());
        EXPECT_EQ(r.exit_code, 2) << args;
        EXPECT_EQ(test::countLines(r.err), 1) << args << ": " << r.err;
        EXPECT_EQ(r.err.rfind("caustic: error: ", 0), 0u) << r.err;
        EXPECT_EQ(dir.files(), before) << args;
    }
}

}  // namespace
}  // namespace caustic
