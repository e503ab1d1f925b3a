// The Surface: PFM + sidecar round trip, interpolation, and the files a
// surface must refuse.

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "caustic/core/io/pfm.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/error.h"
#include "test_support.h"

namespace caustic {
namespace {

Surface ramp() {
    Surface s = makeSlab(7, 5, 0.5, 2.0, Eigen::Vector2d(-1.0, 3.0));
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) s.at(i, j) = static_cast<float>(2.0 + 0.1 * i + 0.03 * j + 1e-7 * i * j);
    s.ior = 1.5;
    s.distance_mm = 300.0;
    s.reflective = true;
    return s;
}

TEST(Surface, PfmAndSidecarRoundTripExactly) {
    test::TempDir dir;
    const Surface s = ramp();
    writeSurface(dir / "lens.pfm", s);
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"lens.json", "lens.pfm", "lens.png"}));
    const Surface b = readSurface(dir / "lens.pfm");
    EXPECT_EQ(b.nx, s.nx);
    EXPECT_EQ(b.ny, s.ny);
    EXPECT_EQ(b.pixel_mm, s.pixel_mm);
    EXPECT_EQ(b.origin_mm, s.origin_mm);
    EXPECT_EQ(b.ior, s.ior);
    EXPECT_EQ(b.distance_mm, s.distance_mm);
    EXPECT_EQ(b.base_thickness_mm, s.base_thickness_mm);
    EXPECT_EQ(b.reflective, s.reflective);
    ASSERT_EQ(b.thickness_mm.size(), s.thickness_mm.size());
    EXPECT_EQ(0, std::memcmp(b.thickness_mm.data(), s.thickness_mm.data(), 4 * s.thickness_mm.size()));
}

TEST(Surface, PfmStoresRowsBottomToTop) {
    // An Image's top row must be the PFM's last row, so any PFM reader shows
    // the picture upright.
    Image img(2, 2);
    img.at(0, 0) = 1.0f;  // top-left
    const std::string bytes = encodePfm(toFloatMap(img));
    float last_row_first[1];
    std::memcpy(last_row_first, bytes.data() + bytes.size() - 8, 4);
    EXPECT_EQ(last_row_first[0], 1.0f);
    const Image back = toImage(decodePfm(bytes, "x"));
    EXPECT_EQ(back.pixels, img.pixels);
}

TEST(Surface, ReadsBigEndianPfm) {
    std::string bytes = "Pf\n1 1\n1.0\n";
    const std::uint32_t bits = __builtin_bswap32(std::bit_cast<std::uint32_t>(2.5f));
    bytes.append(reinterpret_cast<const char*>(&bits), 4);
    EXPECT_EQ(decodePfm(bytes, "be.pfm").values.at(0), 2.5f);
}

TEST(Surface, BilinearInterpolationAndGradient) {
    const Surface s = ramp();
    // A plane is reproduced exactly, with its slope, also in the half-pixel
    // strip outside the outer centres (linear extrapolation).
    for (double x : {-1.0, -0.8, 0.3, 2.49}) {
        for (double y : {3.0, 3.6, 5.49}) {
            const SurfaceSample v = sampleSurface(s, x, y);
            const double u = (x + 1.0) / 0.5 - 0.5, w = (y - 3.0) / 0.5 - 0.5;
            EXPECT_NEAR(v.t_mm, 2.0 + 0.1 * u + 0.03 * w + 1e-7 * u * w, 1e-6) << x << " " << y;
            EXPECT_NEAR(v.gradient.x(), 0.2, 1e-5);
            EXPECT_NEAR(v.gradient.y(), 0.06, 1e-5);
        }
    }
}

class SurfaceFiles : public ::testing::Test {
  protected:
    test::TempDir dir;
    void SetUp() override { writeSurface(dir / "s.pfm", ramp()); }
    void expectRefused(const std::string& fragment) {
        try {
            readSurface(dir / "s.pfm");
            FAIL() << "accepted";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
        }
    }
    void writeMap(const std::vector<float>& values) { writePfm(dir / "s.pfm", FloatMap{7, 5, values}); }
};

TEST_F(SurfaceFiles, NanOrInfiniteThickness) {
    std::vector<float> v(35, 2.0f);
    v[12] = std::nanf("");
    writeMap(v);
    expectRefused("not finite at sample (5, 1)");
    v[12] = INFINITY;
    writeMap(v);
    expectRefused("not finite");
}

TEST_F(SurfaceFiles, NegativeThickness) {
    std::vector<float> v(35, 2.0f);
    v[34] = -0.5f;
    writeMap(v);
    expectRefused("negative thickness -0.5 mm at sample (6, 4)");
}

TEST_F(SurfaceFiles, SidecarThatDisagreesWithThePfm) {
    writePfm(dir / "s.pfm", FloatMap{8, 5, std::vector<float>(40, 2.0f)});
    expectRefused("sidecar says");
}

TEST_F(SurfaceFiles, MissingSidecarTruncatedPfmAndNonsense) {
    std::filesystem::remove(dir / "s.json");
    expectRefused("sidecar");
    SetUp();
    const std::string bytes = test::readBytes(dir / "s.pfm");
    test::writeBytes(dir / "s.pfm", bytes.substr(0, bytes.size() - 5));
    expectRefused("truncated");
    test::writeBytes(dir / "s.pfm", "P6\n1 1\n255\nabc");
    expectRefused("not a PFM");
    test::writeBytes(dir / "s.pfm", "Pf\n100000 100000\n-1\n");
    expectRefused("limit");
}

TEST_F(SurfaceFiles, SidecarOfTheWrongShapeOrOutOfRangeAndTrailingData) {
    const std::string side = test::readBytes(dir / "s.json");
    test::writeBytes(dir / "s.json", "[1, 2, 3]");
    expectRefused("s.json: holds a JSON array");
    auto edited = [&](const std::string& key, const std::string& value) {
        nlohmann::json j = nlohmann::json::parse(side);
        j[key] = nlohmann::json::parse(value);
        test::writeBytes(dir / "s.json", j.dump());
    };
    edited("origin_mm", "[1e308, 0]");
    expectRefused("origin_mm must lie within 10000 mm");
    edited("base_thickness_mm", "-0.5");
    expectRefused("base_thickness_mm must be >= 0");
    edited("frame", "[\"optics\"]");
    expectRefused("\"frame\" must be \"optics\"");
    test::writeBytes(dir / "s.json", side);
    const std::string pfm = test::readBytes(dir / "s.pfm");
    test::writeBytes(dir / "s.pfm", pfm + "tail");
    expectRefused("4 bytes after its 7 x 5 samples");
    test::writeBytes(dir / "s.pfm", pfm);
    EXPECT_NO_THROW(readSurface(dir / "s.pfm"));
}

TEST(Surface, CheckRefusesBadOptics) {
    Surface s = makeSlab(3, 3, 0.1, 1.0);
    s.ior = 1.0;
    EXPECT_THROW(checkSurface(s, "x"), InputError);
    s.ior = 1.5;
    s.distance_mm = 0.0;
    EXPECT_THROW(checkSurface(s, "x"), InputError);
    s.distance_mm = 250.0;
    s.thickness_mm.pop_back();
    EXPECT_THROW(checkSurface(s, "x"), InputError);
}

}  // namespace
}  // namespace caustic
