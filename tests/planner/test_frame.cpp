#include <gtest/gtest.h>

#include <cmath>

#include "caustic/core/util/error.h"
#include "caustic/planner/frame.h"

using namespace caustic;
using namespace caustic::planner;

namespace {
// An asymmetric surface: thickness grows with x and, more steeply, with y.
Surface asymmetric(int nx, int ny, double pixel) {
    Surface s = makeSlab(nx, ny, pixel, 1.0, Eigen::Vector2d(3.0, -2.0));
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) s.at(i, j) = static_cast<float>(1.0 + 0.01 * i + 0.1 * j);
    return s;
}
}  // namespace

TEST(Frame, HalfTurnAboutXMirrorsYAndFlipsZ) {
    Surface s = asymmetric(10, 20, 0.5);  // 5 x 10 mm at (3, -2)
    Stock stock;
    stock.size_x_mm = 20;
    stock.size_y_mm = 30;
    stock.thickness_mm = 8;
    const PartPlacement pl = placePart(s, stock, Eigen::Vector2d(4.0, 6.0));
    // The footprint's corners: optics (3, -2) -> machine (4, 16); optics (3, 8) -> (4, 6).
    const Point3 a = machineFromOptics(pl, {3.0, -2.0, 0.0});
    EXPECT_NEAR(a.x_mm, 4.0, 1e-12);
    EXPECT_NEAR(a.y_mm, 16.0, 1e-12);
    EXPECT_NEAR(a.z_mm, -8.0, 1e-12);                          // the flat face on the floor
    const Point3 b = machineFromOptics(pl, {3.0, 8.0, -1.5});  // a point of the milled face, T = 1.5
    EXPECT_NEAR(b.y_mm, 6.0, 1e-12);
    EXPECT_NEAR(b.z_mm, -6.5, 1e-12);  // 1.5 above the floor
    // Moving +y in optics moves -y in the machine; +x stays +x.
    const Point3 c = machineFromOptics(pl, {4.0, 0.0, 0.0});
    EXPECT_NEAR(c.x_mm - a.x_mm, 1.0, 1e-12);
    EXPECT_NEAR(c.y_mm - a.y_mm, -2.0, 1e-12);
    const Point3 back = opticsFromMachine(pl, machineFromOptics(pl, {1.25, 7.5, -0.75}));
    EXPECT_NEAR(back.x_mm, 1.25, 1e-12);
    EXPECT_NEAR(back.y_mm, 7.5, 1e-12);
    EXPECT_NEAR(back.z_mm, -0.75, 1e-12);
}

TEST(Frame, HeightmapMirrorsRowsAndComesBack) {
    const Surface s = asymmetric(7, 5, 0.02);
    Stock stock;
    const PartPlacement pl = placePart(s, stock);
    const Heightmap h = machineHeightmap(s, pl, 3);
    ASSERT_EQ(h.nx, 13);
    ASSERT_EQ(h.ny, 11);
    // Optics sample (i, j) is machine sample (i + 3, ny - 1 - j + 3), at the point machineFromOptics gives.
    for (int j = 0; j < s.ny; ++j)
        for (int i = 0; i < s.nx; ++i) {
            const int mi = i + 3, mj = s.ny - 1 - j + 3;
            EXPECT_DOUBLE_EQ(h.at(mi, mj), pl.floor_z_mm + s.at(i, j));
            const Eigen::Vector2d o = s.sampleMm(i, j);
            const Point3 m = machineFromOptics(pl, {o.x(), o.y(), -s.at(i, j)});
            EXPECT_NEAR(h.xMm(mi), m.x_mm, 1e-9);
            EXPECT_NEAR(h.yMm(mj), m.y_mm, 1e-9);
            EXPECT_NEAR(h.at(mi, mj), m.z_mm, 1e-6);
        }
    // The moat holds the part's lowest z.
    EXPECT_DOUBLE_EQ(h.at(0, 0), pl.floor_z_mm + 1.0);
    const Surface back = opticsSurface(h, pl, s);
    EXPECT_EQ(back.thickness_mm, s.thickness_mm);
    EXPECT_EQ(back.origin_mm, s.origin_mm);
}

TEST(Frame, PlacementChecksNameTheProblem) {
    const Machine machine;
    Stock stock;  // 100 x 100 x 10
    auto error = [&](const Surface& s) {
        try {
            checkPlacement(s, placePart(s, stock), stock, machine, "lens.pfm");
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_EQ(error(makeSlab(100, 100, 1.0, 5.0)), "");
    EXPECT_NE(error(makeSlab(101, 50, 1.0, 5.0)).find("larger than the stock"), std::string::npos);
    EXPECT_NE(error(makeSlab(700, 50, 1.0, 5.0)).find("larger than the envelope"), std::string::npos);
    EXPECT_NE(error(makeSlab(50, 50, 1.0, 10.5)).find("deeper than the stock"), std::string::npos);
    const Surface s = makeSlab(50, 50, 1.0, 5.0);
    EXPECT_THROW(checkPlacement(s, placePart(s, stock, Eigen::Vector2d(60, 0)), stock, machine, "x"), InputError);
}
