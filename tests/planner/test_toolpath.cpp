#include <gtest/gtest.h>

#include <cmath>

#include "caustic/planner/toolpath.h"

using namespace caustic::planner;

TEST(Toolpath, PassLengthSplitsRapidFromFeed) {
    ToolpathPass pass;
    pass.moves = {{MoveKind::Rapid, {3, 4, 5}},   // 5 + ... from (0,0,5): 5
                  {MoveKind::Plunge, {3, 4, 1}},  // 4
                  {MoveKind::Cut, {6, 8, 1}},     // 5
                  {MoveKind::Rapid, {6, 8, 5}}};  // 4
    const PathLength len = passLength(pass, {0, 0, 5});
    EXPECT_DOUBLE_EQ(len.total_mm, 18.0);
    EXPECT_DOUBLE_EQ(len.feed_mm, 9.0);
}

TEST(Toolpath, BoundsCoverEveryPass) {
    Toolpath path;
    EXPECT_TRUE(toolpathBounds(path).empty);
    ToolpathPass a, b;
    a.moves = {{MoveKind::Rapid, {1, 2, 3}}, {MoveKind::Cut, {-1, 5, 0.5}}};
    b.moves = {{MoveKind::Cut, {7, -2, 1}}};
    path.passes = {a, b};
    const Box3 box = toolpathBounds(path);
    ASSERT_FALSE(box.empty);
    EXPECT_EQ(box.lo, (Point3{-1, -2, 0.5}));
    EXPECT_EQ(box.hi, (Point3{7, 5, 3}));
}
