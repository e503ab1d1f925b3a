#include <gtest/gtest.h>

#include <random>

#include "caustic/core/util/error.h"
#include "caustic/planner/toolpath_io.h"
#include "test_support.h"

using namespace caustic::planner;

TEST(ToolpathFile, RoundTripsExactly) {
    Toolpath path;
    path.machine = "Roland EGX-600";
    path.tool = "C2-171-010K (30 deg, unverified)";
    path.park_mm = {0, 0, 5};
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-50.0, 50.0);
    for (int p = 0; p < 3; ++p) {
        ToolpathPass pass;
        pass.name = p == 0 ? "rough" : "fine";
        if (p == 0) pass.tool = "flat end mill 3.175 mm";  // a pass with a tool of its own
        pass.raster_axis = p == 1 ? 'y' : 'x';
        pass.stepover_mm = 0.16 / (p + 1);
        pass.feed_mm_s = 1.0 / 3.0;
        pass.spindle_rpm = 17321.5;
        for (int k = 0; k < 500; ++k)
            pass.moves.push_back({static_cast<MoveKind>(k % 3), {u(rng), u(rng), u(rng) * 1e-7}});
        if (p == 0) {
            pass.layer_z_mm = {-1.5, -3.0};
            pass.layer_first_move = {0, 250};
        }
        path.passes.push_back(pass);
    }
    path.passes.push_back(ToolpathPass{});  // an empty pass survives too
    caustic::test::TempDir dir;
    writeToolpath(dir / "t.ctp", path);
    const Toolpath back = readToolpath(dir / "t.ctp");
    EXPECT_EQ(back.machine, path.machine);
    EXPECT_EQ(back.tool, path.tool);
    EXPECT_EQ(back.park_mm, path.park_mm);
    ASSERT_EQ(back.passes.size(), path.passes.size());
    for (std::size_t p = 0; p < path.passes.size(); ++p) {
        const ToolpathPass &a = path.passes[p], &b = back.passes[p];
        EXPECT_EQ(a.name, b.name);
        EXPECT_EQ(a.tool, b.tool);
        EXPECT_EQ(a.raster_axis, b.raster_axis);
        EXPECT_EQ(a.stepover_mm, b.stepover_mm);
        EXPECT_EQ(a.feed_mm_s, b.feed_mm_s);
        EXPECT_EQ(a.plunge_feed_mm_s, b.plunge_feed_mm_s);
        EXPECT_EQ(a.rapid_mm_s, b.rapid_mm_s);
        EXPECT_EQ(a.spindle_rpm, b.spindle_rpm);
        EXPECT_EQ(a.safe_z_mm, b.safe_z_mm);
        EXPECT_EQ(a.layer_z_mm, b.layer_z_mm);
        EXPECT_EQ(a.layer_first_move, b.layer_first_move);
        EXPECT_EQ(a.moves, b.moves);
    }
    EXPECT_EQ(formatToolpath(back), formatToolpath(path));
    // Two tools: the rough pass's, then the toolpath's for the rest.
    const std::vector<ToolRun> runs = toolRuns(back);
    ASSERT_EQ(runs.size(), 2u);
    EXPECT_EQ(runs[0].tool, "flat end mill 3.175 mm");
    EXPECT_EQ(runs[0].first_pass, 0u);
    EXPECT_EQ(runs[0].end_pass, 1u);
    EXPECT_EQ(runs[1].tool, path.tool);
    EXPECT_EQ(runs[1].end_pass, path.passes.size());
    const Toolpath second = runToolpath(back, runs[1]);
    EXPECT_EQ(second.tool, path.tool);
    ASSERT_EQ(second.passes.size(), path.passes.size() - 1);
    EXPECT_EQ(second.passes[0].moves, path.passes[1].moves);
}

TEST(ToolpathFile, MalformedFilesNameTheLine) {
    auto error = [](const std::string& text) {
        try {
            parseToolpath(text, "t.ctp");
        } catch (const caustic::InputError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    const std::string head = "caustic-toolpath 1\nmachine m\ntool t\npark 0 0 5\n";
    const std::string pass =
        "pass fine\naxis x\nstepover_mm 0.02\nfeed_mm_s 5\nplunge_feed_mm_s 1\nrapid_mm_s 100\n"
        "spindle_rpm 20000\nsafe_z_mm 5\nlayers 0\n";
    EXPECT_EQ(error(head + pass + "moves 1\nC 1 2 3\nend\n"), "");
    EXPECT_NE(error("G0 X1\n").find("t.ctp:1"), std::string::npos);
    EXPECT_NE(error(head + pass + "moves 2\nC 1 2 3\nend\n").find("t.ctp:16"), std::string::npos);
    EXPECT_NE(error(head + pass + "moves 1\nC 1 2\nend\n").find("expected 3 numbers"), std::string::npos);
    EXPECT_NE(error(head + pass + "moves 1\nX 1 2 3\nend\n").find("expected a move"), std::string::npos);
    EXPECT_NE(error(head + pass + "moves 1\nC 1 2 3x\nend\n").find("not a number"), std::string::npos);
    EXPECT_NE(error(head + pass + "moves 1\nC 1 2 3\n").find("unexpected end"), std::string::npos);
    EXPECT_THROW(readToolpath("/nonexistent/t.ctp"), caustic::InputError);
}
