#include <gtest/gtest.h>

#include "caustic/core/util/error.h"
#include "caustic/planner/estimate.h"
#include "caustic/postproc/program_estimate.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/rml1_writer.h"
#include "postproc/postproc_test_support.h"
#include "test_support.h"

using namespace caustic;
using namespace caustic::postproc;

TEST(ProgramEstimate, OneStraightCutIsTheTrapezoid) {
    planner::Machine m;  // a = 500 mm/s^2
    const std::string text = "G21 G90 G94\nS10000 M3\nG1 X100 F300\nG4 P1.5\n";
    const ParsedProgram p = parseProgram(Language::Gcode, text);
    ASSERT_TRUE(p.errors.empty());
    const ProgramEstimate e = estimateProgram(p, m);
    ASSERT_EQ(e.passes.size(), 1u);
    EXPECT_EQ(e.passes[0].name, "program");
    // 100 mm at 5 mm/s from rest to rest: 100 / 5 + 5 / 500; then the 1.5 s dwell.
    EXPECT_NEAR(e.time_s, 20.0 + 0.01 + 1.5, 1e-9);
    EXPECT_NEAR(e.distance_mm, 100.0, 1e-12);
    EXPECT_NEAR(e.cut_mm, 100.0, 1e-12);
    EXPECT_EQ(e.bytes, static_cast<double>(text.size()));
    EXPECT_NEAR(e.passes[0].link_bytes_s, text.size() / e.time_s, 1e-9);
    EXPECT_DOUBLE_EQ(e.link_capacity_bytes_s, 960.0);
    EXPECT_TRUE(e.passes[0].link_keeps_up);
}

TEST(ProgramEstimate, PassesFromTheSidecarAndTheLinkThatCannotKeepUp) {
    test::TempDir dir;
    const planner::Toolpath t = test::sampleToolpath();
    const PostOptions o = test::egxOptions();
    const Program written = writeRml1(t, o);
    writeProgramFiles(dir / "job.rml", written);
    ParsedProgram parsed = readProgramFile(dir / "job.rml", Language::Rml1);
    ASSERT_TRUE(readProgramMetadata(dir / "job.rml", parsed.program));
    ASSERT_EQ(parsed.program.passes.size(), 2u);
    EXPECT_EQ(parsed.program.passes[1].name, "fine");
    EXPECT_EQ(parsed.program.passes[1].first_command, written.passes[1].first_command);
    EXPECT_EQ(parsed.program.commands[written.passes[1].first_command].pass, 1);
    EXPECT_EQ(parsed.program.machine, "Roland EGX-600");

    const ProgramEstimate e = estimateProgram(parsed, o.machine);
    ASSERT_EQ(e.passes.size(), 3u);  // draft, fine, the prologue and epilogue
    EXPECT_EQ(e.passes[0].name, "draft");
    EXPECT_EQ(e.passes[2].name, "(outside passes)");
    double sum = 0.0, bytes = 0.0;
    for (const auto& p : e.passes) {
        sum += p.time_s;
        bytes += p.bytes;
    }
    EXPECT_NEAR(sum, e.time_s, 1e-9);
    EXPECT_EQ(bytes, static_cast<double>(written.text.size()));
    // Rapids are told apart from cuts in RML-1 by their speed and height.
    EXPECT_GT(e.passes[0].rapid_mm, 0.0);
    EXPECT_GT(e.passes[1].cut_mm, 0.0);
    // The fine pass: a point every 0.02 mm at 5 mm/s is ~250 moves/s: the link cannot keep up.
    EXPECT_GT(e.passes[1].peak_link_bytes_s, e.link_capacity_bytes_s);
    EXPECT_FALSE(e.passes[1].link_keeps_up);
    EXPECT_GT(e.passes[1].link_limited_time_s, e.passes[1].time_s);
    // The planner's estimate of the toolpath is close to the program's, which also waits 2 s for the
    // spindle to reach the fine pass's speed (and rounds, merges and stops at speed changes).
    const planner::TimeEstimate direct = planner::estimateTime(t, o.machine);
    EXPECT_NEAR(e.passes[1].time_s - 2.0, direct.passes[1].time_s, 0.05 * direct.passes[1].time_s);
    EXPECT_NEAR(e.passes[1].cut_mm, direct.passes[1].cut_mm, 0.05 * direct.passes[1].cut_mm);
    EXPECT_EQ(e.passes[2].cut_mm, 0.0);  // the prologue and the park: the spindle is off
    // A sidecar of other bytes is refused.
    test::writeBytes(dir / "job.rml", written.text + "PA;\n");
    ParsedProgram other = readProgramFile(dir / "job.rml", Language::Rml1);
    EXPECT_THROW(readProgramMetadata(dir / "job.rml", other.program), InputError);
    EXPECT_FALSE(readProgramMetadata(dir / "nothing.rml", other.program));
}
