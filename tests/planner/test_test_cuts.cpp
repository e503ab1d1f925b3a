// The coupon's test cuts: the pass that makes them, and what they measure. The
// groove's width as the exact swept face cuts it is the closed form's, and the
// ramp's floor has one tread per mechanical step.

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "caustic/core/util/error.h"
#include "caustic/planner/swept_face.h"
#include "caustic/planner/test_cuts.h"

using namespace caustic;
using namespace caustic::planner;

namespace {

std::vector<TipSegment> segmentsOf(const ToolpathPass& p) {
    std::vector<TipSegment> s;
    Point3 at{p.moves.front().to.x_mm, p.moves.front().to.y_mm, p.safe_z_mm};
    for (const ToolpathMove& m : p.moves) s.push_back({at, m.to}), at = m.to;
    return s;
}

}  // namespace

TEST(TestCuts, PassPlungesCutsAndRetracts) {
    Machine m;
    Tool t;
    t.fine.feed_mm_s = 500.0;  // above the machine's: clamped
    const std::vector<TestCut> cuts = {{"groove", {1, 2, -0.5}, {6, 2, -0.5}}, {"ramp", {1, 4, -0.2}, {11, 4, -0.25}}};
    const ToolpathPass p = testCutsPass(cuts, t, m, 0.0);
    ASSERT_EQ(p.moves.size(), 8u);
    EXPECT_EQ(p.moves[0].kind, MoveKind::Rapid);
    EXPECT_EQ(p.moves[0].to, (Point3{1, 2, m.safe_z_mm}));
    EXPECT_EQ(p.moves[1].kind, MoveKind::Plunge);
    EXPECT_EQ(p.moves[1].to, cuts[0].from_mm);
    EXPECT_EQ(p.moves[2].kind, MoveKind::Cut);
    EXPECT_EQ(p.moves[2].to, cuts[0].to_mm);
    EXPECT_EQ(p.moves[3].to, (Point3{6, 2, m.safe_z_mm}));
    EXPECT_EQ(p.moves[6].to, cuts[1].to_mm);
    EXPECT_EQ(p.feed_mm_s, m.max_feed_xy_mm_s);
    EXPECT_THROW(testCutsPass({{"above", {0, 0, -0.1}, {1, 0, 0.0}}}, t, m, 0.0), InputError);
}

TEST(TestCuts, GrooveWidthGivesBackTheConeAngle) {
    Tool t;
    t.cone_angle_rad = M_PI / 2.0;  // 90 deg: the width grows by 2 D
    EXPECT_NEAR(grooveWidthMm(t, 0.5), t.tip_diameter_mm + 1.0, 1e-12);
    for (double deg : {20.0, 30.0, 60.0}) {
        t.cone_angle_rad = deg * M_PI / 180.0;
        EXPECT_NEAR(coneAngleFromGrooveRad(t, 0.5, grooveWidthMm(t, 0.5)), t.cone_angle_rad, 1e-12);
    }
    // The exact swept face of the groove is that wide where it breaks the top.
    t.cone_angle_rad = 30.0 * M_PI / 180.0;
    const ToolpathPass p = testCutsPass({{"groove", {1, 1, -0.5}, {4, 1, -0.5}}}, t, Machine{}, 0.0);
    const NodeGrid g{.nx = 10, .ny = 2000, .pixel_mm = 0.001, .x0_mm = 2.0, .y0_mm = 0.0};  // across it at x = 2
    const Heightmap f = sweptFace(segmentsOf(p), t, g);
    int cut = 0;
    for (int j = 0; j < g.ny; ++j) cut += f.at(0, j) < -1e-9;
    EXPECT_NEAR(cut * g.pixel_mm, grooveWidthMm(t, 0.5), 2 * g.pixel_mm);
    Tool flat = t;
    flat.shape = CutterShape::FlatEnd;
    flat.flute_length_mm = 5.0;
    EXPECT_THROW(grooveWidthMm(flat, 0.5), InputError);
    EXPECT_THROW(grooveWidthMm(t, 0.0), InputError);
    EXPECT_THROW(grooveWidthMm(t, 50.0), InputError);  // above the cone, into the shank
    EXPECT_THROW(coneAngleFromGrooveRad(t, 0.5, 0.1), InputError);
}

// One straight move down 0.05 mm over 20 mm: as many risers on its floor as
// mechanical steps in 0.05 mm, the treads between them 20 mm / risers long; a
// continuous Z leaves a smooth slope.
TEST(TestCuts, RampFloorHasOneTreadPerMechanicalStep) {
    const Tool t;
    const ToolpathPass p = testCutsPass({{"ramp", {0, 1, -0.20}, {20, 1, -0.25}}}, t, Machine{}, 0.0);
    const NodeGrid g{
        .nx = 20000, .ny = 1, .pixel_mm = 0.001, .x0_mm = 0.0, .y0_mm = 1.0 - 0.0005};  // along its axis, end to end
    for (double step : {0.01, 0.0025}) {
        SweptFaceOptions o;
        o.mechanical_step_mm = step;
        const Heightmap f = sweptFace(segmentsOf(p), t, g, o);
        std::map<long, int> tread_nodes;  // nodes on each level
        for (int i = 0; i < g.nx; ++i) {
            const double q = f.at(i, 0) / step;
            if (std::abs(q - std::round(q)) < 1e-6) ++tread_nodes[std::lround(q)];  // not on a riser's flank
        }
        const long risers = std::lround(0.05 / step);
        ASSERT_EQ(tread_nodes.size(), static_cast<std::size_t>(risers) + 1) << step;
        // Rounded to the nearest step, the inner treads are 20 mm / risers long, the end ones about half that.
        for (const auto& [level, nodes] : tread_nodes) {
            if (level != tread_nodes.begin()->first && level != tread_nodes.rbegin()->first) {
                EXPECT_NEAR(nodes * g.pixel_mm, 20.0 / risers, 0.01) << step << " level " << level;
            }
        }
    }
    const Heightmap smooth = sweptFace(segmentsOf(p), t, g);
    // The tip's flat sees the floor a tip radius ahead of it: z at x + 0.065 mm.
    EXPECT_NEAR(smooth.at(0, 0), -0.20 - 0.0025 * (0.0005 + 0.5 * t.tip_diameter_mm), 1e-9);
    EXPECT_NEAR(smooth.at(g.nx - 1, 0), -0.25, 1e-9);
    for (int i = 1; g.xMm(i) < 19.9; ++i) EXPECT_LT(smooth.at(i, 0), smooth.at(i - 1, 0));
}
