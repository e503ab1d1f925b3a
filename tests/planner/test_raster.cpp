#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "caustic/planner/compensate.h"
#include "caustic/planner/raster.h"

using namespace caustic::planner;

TEST(Raster, OneSidedSimplificationNeverDipsBelowThePath) {
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int trial = 0; trial < 50; ++trial) {
        const int m = 2 + trial * 20;
        std::vector<double> s(m), z(m);
        double slope = 0.0, h = 0.0;
        for (int k = 0; k < m; ++k) {
            s[k] = (trial % 2 ? -1.0 : 1.0) * 0.02 * k;  // both directions
            slope += 0.002 * n(rng);
            h += slope + (trial % 3 == 0 ? 0.001 * n(rng) : 0.0);
            z[k] = h;
        }
        const double tol = 0.005;
        const SimplifiedRun r = simplifyOneSided(s, z, tol);
        ASSERT_EQ(r.index.front(), 0);
        ASSERT_EQ(r.index.back(), m - 1);
        ASSERT_EQ(r.z_mm.front(), z.front());
        ASSERT_EQ(r.z_mm.back(), z.back());
        for (std::size_t q = 0; q + 1 < r.index.size(); ++q) {
            const int a = r.index[q], b = r.index[q + 1];
            ASSERT_LT(a, b);
            for (int k = a; k <= b; ++k) {
                const double t = (s[k] - s[a]) / (s[b] - s[a]);
                const double v = r.z_mm[q] + t * (r.z_mm[q + 1] - r.z_mm[q]);
                ASSERT_GE(v, z[k]) << "trial " << trial << " k " << k;
                ASSERT_LE(v, z[k] + tol + 1e-12);
            }
        }
        if (m > 100 && trial % 3 != 0) {
            EXPECT_LT(r.index.size(), static_cast<std::size_t>(m) / 3);  // smooth runs shrink
        }
    }
    // A straight line keeps its two ends only.
    const SimplifiedRun line = simplifyOneSided({0, 1, 2, 3, 4}, {0, 0.5, 1, 1.5, 2}, 0.001);
    EXPECT_EQ(line.index, (std::vector<int>{0, 4}));
}

TEST(Raster, LinesAndLinksFollowTheCompensatedSurface) {
    Heightmap comp(30, 20, 0.02, 1.0, 2.0, -1.0);
    for (int j = 0; j < comp.ny; ++j)
        for (int i = 0; i < comp.nx; ++i) comp.at(i, j) = -1.0 - 0.01 * i * i * 0.02 - 0.003 * j;
    Tool tool;
    Machine machine;
    for (const char axis : {'x', 'y'})
        for (const bool zigzag : {true, false}) {
            RasterOptions o;
            o.axis = axis;
            o.zigzag = zigzag;
            o.tolerance_mm = 0.0;  // every sample
            const ToolpathPass p = planFinePass(comp, tool, machine, o);
            const int lines = axis == 'x' ? comp.ny : comp.nx, along = axis == 'x' ? comp.nx : comp.ny;
            std::size_t rapids = 0, plunges = 0, cuts = 0;
            for (const ToolpathMove& m : p.moves) {
                if (m.kind == MoveKind::Rapid) {
                    ++rapids;
                    EXPECT_EQ(m.to.z_mm, p.safe_z_mm);
                } else {
                    if (m.kind == MoveKind::Plunge)
                        ++plunges;
                    else
                        ++cuts;
                    // Every feed move ends on a sample, at its compensated height.
                    const long i = std::lround((m.to.x_mm - comp.x0_mm) / comp.pixel_mm - 0.5);
                    const long j = std::lround((m.to.y_mm - comp.y0_mm) / comp.pixel_mm - 0.5);
                    ASSERT_NEAR(comp.xMm(i), m.to.x_mm, 1e-12);
                    ASSERT_NEAR(comp.yMm(j), m.to.y_mm, 1e-12);
                    EXPECT_EQ(m.to.z_mm, comp.at(i, j));
                }
            }
            EXPECT_EQ(p.moves.front().kind, MoveKind::Rapid);
            EXPECT_EQ(p.moves.back().kind, MoveKind::Rapid);
            if (zigzag) {
                EXPECT_EQ(plunges, 1u);
                EXPECT_EQ(rapids, 2u);
                EXPECT_EQ(cuts, static_cast<std::size_t>(lines * (along - 1) + (lines - 1)));
            } else {
                EXPECT_EQ(plunges, static_cast<std::size_t>(lines));
                EXPECT_EQ(rapids, static_cast<std::size_t>(2 * lines));
                EXPECT_EQ(cuts, static_cast<std::size_t>(lines * (along - 1)));
            }
        }
    // The draft's lines are 0.16 mm = 8 pixels apart, the last one included.
    EXPECT_EQ(rasterLines(comp, 'x', 0.16), (std::vector<int>{0, 8, 16, 19}));
    EXPECT_DOUBLE_EQ(effectiveStepoverMm(0.165, 0.02), 0.16);
}

TEST(Raster, DraftLayersAreEqualAndAtMostTheirDepth) {
    Heightmap comp(40, 40, 0.02, 0.0, 0.0, 0.0);
    for (int j = 0; j < comp.ny; ++j)
        for (int i = 0; i < comp.nx; ++i) comp.at(i, j) = -0.5 - 6.0 * i / 39.0;  // 0.5 to 6.5 mm deep
    Tool tool;
    const ToolpathPass d = planDraftPass(comp, tool, Machine{}, RasterOptions{});
    // Down to 6.3 mm (leave 0.2): four layers of 1.575 mm.
    ASSERT_EQ(d.layer_z_mm.size(), 4u);
    double above = 0.0;
    for (double z : d.layer_z_mm) {
        EXPECT_NEAR(above - z, 6.3 / 4, 1e-9);
        above = z;
    }
    EXPECT_NEAR(d.layer_z_mm.back(), -6.3, 1e-12);
    for (std::size_t l = 0; l < d.layer_z_mm.size(); ++l) {
        const std::size_t end = l + 1 < d.layer_z_mm.size() ? d.layer_first_move[l + 1] : d.moves.size();
        for (std::size_t k = d.layer_first_move[l]; k < end; ++k)
            if (d.moves[k].kind != MoveKind::Rapid) {
                EXPECT_GE(d.moves[k].to.z_mm, d.layer_z_mm[l] - 1e-12);
            }
    }
}
