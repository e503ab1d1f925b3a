// The RML-1 and G-code writers: round trips through the parsers, golden
// programs, refusals, and the safe start and end.

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "caustic/core/util/error.h"
#include "caustic/postproc/dialect.h"
#include "caustic/postproc/gcode_writer.h"
#include "caustic/postproc/program_reader.h"
#include "caustic/postproc/rml1_writer.h"
#include "postproc/postproc_test_support.h"

using namespace caustic;
using namespace caustic::postproc;
using planner::MoveKind;

namespace {

Program write(Language lang, const planner::Toolpath& t, const PostOptions& o) {
    return lang == Language::Rml1 ? writeRml1(t, o) : writeGcode(t, o);
}

ParsedProgram parseOk(const Program& p) {
    ParsedProgram parsed = parseProgram(p.language, p.text);
    EXPECT_TRUE(parsed.errors.empty()) << parsed.errors.front().describe();
    return parsed;
}

// The command bodies of a program, without blanks ("Z1,2,3"; "G1 X1 F300" → "G1X1F300").
std::vector<std::string> bodies(const Program& p) {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < p.commands.size(); ++i) {
        std::string b;
        for (char c : commandBody(p, i))
            if (c != ' ' && c != '\t') b += c;
        out.push_back(b);
    }
    return out;
}

// A small job: one pass, a plunge, three cuts (one of them below the others, on
// the line: merged), a retract. Park at (0, 95, 20).
planner::Toolpath goldenToolpath() {
    planner::Toolpath t;
    t.machine = "Roland EGX-600";
    t.tool = "C2-171-010K";
    t.park_mm = {0.0, 95.0, 20.0};
    planner::ToolpathPass p;
    p.name = "fine";
    p.feed_mm_s = 5.0;
    p.plunge_feed_mm_s = 2.0;
    p.rapid_mm_s = 25.0;
    p.spindle_rpm = 20000.0;
    p.safe_z_mm = 5.0;
    p.moves = {{MoveKind::Rapid, {10.0, 20.0, 5.0}},    {MoveKind::Plunge, {10.0, 20.0, -0.5}},
               {MoveKind::Cut, {10.5, 20.0, -0.5041}},  {MoveKind::Cut, {11.0, 20.0, -0.5}},
               {MoveKind::Cut, {11.0, 20.02, -0.4953}}, {MoveKind::Rapid, {11.0, 20.02, 5.0}}};
    t.passes = {p};
    return t;
}

class Writers : public ::testing::TestWithParam<Language> {};

}  // namespace

// Reviewed by hand against docs/machining.md: 0.01 mm steps; ";;^IN;" then spindle off,
// absolute, the pen-up height at the safe height and PU to raise where the tool
// is; V before each change of speed (rapid 25, plunge 2, cut 5 mm/s); !RC 9 is
// 20 571 rev/min (the nearest code to 20 000 on 1..15 over 8 000..30 000); !MC1
// and a 2 s spin-up before the plunge; (10.5, 20, -0.5041) rounds up to -50 and
// sits on the line from (10, 20) to (11, 20): merged; -0.4953 rounds up to -49;
// at the end spindle off, up to the park height, then across.
TEST(Rml1Writer, GoldenProgram) {
    const Program p = writeRml1(goldenToolpath(), test::egxOptions());
    const std::vector<std::string> expected = {"",
                                               "^IN",
                                               "!MC0",
                                               "PA",
                                               "!PZ500,500",
                                               "!VZ25",
                                               "PU",
                                               "V25",
                                               "Z1000,2000,500",
                                               "!RC9",
                                               "!MC1",
                                               "W2000",
                                               "V2",
                                               "Z1000,2000,-50",
                                               "V5",
                                               "Z1100,2000,-50",
                                               "Z1100,2002,-49",
                                               "V25",
                                               "Z1100,2002,500",
                                               "!MC0",
                                               "Z1100,2002,2000",
                                               "Z0,9500,2000"};
    EXPECT_EQ(bodies(p), expected);
    // Kinds and passes as a streamer sees them.
    ASSERT_EQ(p.commands.size(), expected.size());
    EXPECT_EQ(p.commands[13].kind, CommandKind::Plunge);
    EXPECT_EQ(p.commands[15].kind, CommandKind::Cut);
    EXPECT_EQ(p.commands[8].kind, CommandKind::Rapid);
    EXPECT_EQ(p.commands[1].repeatable, false);  // ^IN resets
    ASSERT_EQ(p.passes.size(), 1u);
    EXPECT_EQ(p.passes[0].name, "fine");
    EXPECT_EQ(p.passes[0].first_command, 7u);
    EXPECT_EQ(p.passes[0].end_command, 19u);
    EXPECT_NEAR(p.passes[0].spindle_rpm, 8000.0 + 8.0 / 14.0 * 22000.0, 1e-9);
    for (std::size_t i = 0; i < p.commands.size(); ++i) EXPECT_EQ(p.commands[i].pass, (i >= 7 && i < 19) ? 0 : -1) << i;
    EXPECT_EQ(p.quantisation.merged_points, 1u);
    EXPECT_NEAR(p.quantisation.max_z_raise_mm, 0.0053, 1e-9);
    EXPECT_EQ(p.quantisation.max_xy_error_mm, 0.0);
}

// The same job in G-code (grbl): G21 G90 G94, G17, M5, up to safe height; G0 to
// the start, S M3 and G4 P2 before the plunge; F in mm/min (120 plunge, 300 cut)
// only when it changes; unchanged axes left out; G0 up, M5, park, M2.
TEST(GcodeWriter, GoldenProgram) {
    const Program p = writeGcode(goldenToolpath(), test::egxOptions());
    const std::vector<std::string> expected = {"(causticprogramforRolandEGX-600,toolC2-171-010K)",
                                               "G21G90G94",
                                               "G17",
                                               "M5",
                                               "G0Z5",
                                               "(passfine:feed5mm/s,spindle20000rev/min)",
                                               "G0X10Y20",
                                               "S20000M3",
                                               "G4P2",
                                               "G1Z-0.5F120",
                                               "G1X11F300",
                                               "G1Y20.02Z-0.49",
                                               "G0Z5",
                                               "M5",
                                               "G0Z20",
                                               "G0X0Y95",
                                               "M2"};
    EXPECT_EQ(bodies(p), expected);
    EXPECT_EQ(p.commands.back().kind, CommandKind::End);
    EXPECT_EQ(p.commands[0].kind, CommandKind::Comment);
    EXPECT_EQ(p.commands[9].kind, CommandKind::Plunge);
    EXPECT_EQ(p.commands[10].kind, CommandKind::Cut);
    // Each command is one line.
    for (std::size_t i = 0; i < p.commands.size(); ++i) EXPECT_EQ(p.commands[i].line, i + 1);
}

TEST_P(Writers, CommandsTileTheTextAndParseToTheSameKinds) {
    const Program p = write(GetParam(), test::sampleToolpath(), test::egxOptions());
    std::uint64_t at = 0;
    for (const Command& c : p.commands) {
        EXPECT_EQ(c.offset, at);
        at += c.length;
    }
    EXPECT_EQ(at, p.text.size());
    const ParsedProgram parsed = parseOk(p);
    ASSERT_EQ(parsed.program.commands.size(), p.commands.size());
    for (std::size_t i = 0; i < p.commands.size(); ++i) {
        EXPECT_EQ(parsed.program.commands[i].offset, p.commands[i].offset) << i;
        EXPECT_EQ(parsed.program.commands[i].length, p.commands[i].length) << i;
        EXPECT_EQ(parsed.program.commands[i].line, p.commands[i].line) << i;
        // RML-1 has no rapid move of its own: the writer's rapids are Z moves at the rapid speed.
        const CommandKind k = p.commands[i].kind, got = parsed.program.commands[i].kind;
        if (GetParam() == Language::Rml1 && k == CommandKind::Rapid)
            EXPECT_TRUE(got == CommandKind::Rapid || got == CommandKind::Cut) << i << ": " << commandBody(p, i);
        else
            EXPECT_EQ(got, k) << i << ": " << commandBody(p, i);
    }
}

TEST_P(Writers, RoundTripWithinHalfAStep) {
    for (bool on_grid : {true, false}) {
        SCOPED_TRACE(on_grid ? "points on the grid" : "points off the grid");
        const planner::Toolpath t = test::sampleToolpath(on_grid);
        PostOptions o = test::egxOptions();
        o.merge_collinear = false;
        const Program p = write(GetParam(), t, o);
        const ParsedProgram parsed = parseOk(p);
        const double step = planner::programStepMm(o.machine, GetParam());
        // Heights round up by less than a step, plus the XY raise when off the grid.
        const double above = step + (on_grid ? 0.0 : o.xy_slope_bound * step * 0.7072);
        test::expectRoundTrip(t, parsed.moves, step, above, GetParam() == Language::Rml1);
        if (on_grid) {
            EXPECT_LT(p.quantisation.max_xy_error_mm, 1e-9);
        } else
            EXPECT_NEAR(p.quantisation.max_xy_error_mm, std::hypot(0.00337, 0.00337), 1e-6);
        EXPECT_GE(p.quantisation.max_z_raise_mm, 0.0);
        EXPECT_LT(p.quantisation.max_z_raise_mm, above);
        EXPECT_EQ(p.quantisation.points, t.passes[0].moves.size() + t.passes[1].moves.size());
    }
}

TEST_P(Writers, MergingStaysAboveThePathWithinTheTolerance) {
    const planner::Toolpath t = test::sampleToolpath();
    for (double tol : {0.0, 0.005}) {
        PostOptions o = test::egxOptions();
        o.merge_tolerance_mm = tol;
        const Program p = write(GetParam(), t, o);
        const ParsedProgram parsed = parseOk(p);
        const double step = planner::programStepMm(o.machine, GetParam());
        // Every planned cut point lies under a parsed feed move at its XY, by at most a step + tol.
        for (const auto& pass : t.passes)
            for (const auto& m : pass.moves) {
                if (m.kind != MoveKind::Cut) continue;
                bool under = false;
                for (const CanonicalMove& c : parsed.moves) {
                    if (c.motion != Motion::Feed || c.from_mm.y_mm != c.to_mm.y_mm) continue;
                    if (std::abs(c.to_mm.y_mm - m.to.y_mm) > 0.5 * step) continue;
                    const double lo = std::min(c.from_mm.x_mm, c.to_mm.x_mm),
                                 hi = std::max(c.from_mm.x_mm, c.to_mm.x_mm);
                    if (m.to.x_mm < lo - 0.5 * step || m.to.x_mm > hi + 0.5 * step || hi == lo) continue;
                    const double s =
                        std::clamp((m.to.x_mm - c.from_mm.x_mm) / (c.to_mm.x_mm - c.from_mm.x_mm), 0.0, 1.0);
                    const double z = c.from_mm.z_mm + s * (c.to_mm.z_mm - c.from_mm.z_mm);
                    if (z >= m.to.z_mm - 1e-9 && z <= m.to.z_mm + step + tol + 1e-9) under = true;
                }
                EXPECT_TRUE(under) << pass.name << " (" << m.to.x_mm << ", " << m.to.y_mm << ", " << m.to.z_mm << ")";
            }
        if (tol > 0) {
            EXPECT_GT(p.quantisation.merged_points, 0u);
        }
    }
}

TEST_P(Writers, SpindleOnBeforeCuttingAndProgramsEndRaisedAndParked) {
    const planner::Toolpath t = test::sampleToolpath();
    const PostOptions o = test::egxOptions();
    const Program p = write(GetParam(), t, o);
    const ParsedProgram parsed = parseOk(p);
    const double step = planner::programStepMm(o.machine, GetParam());
    test::expectSafe(parsed.moves, parsed.final_state, 3.0, t.park_mm, step);
    // The spindle goes on before the first feed move and off once, at the end, after the last cut.
    std::size_t first_feed = 0, last_feed = 0;
    for (std::size_t k = 0; k < parsed.moves.size(); ++k)
        if (parsed.moves[k].to_mm.z_mm < 0.0) {
            if (!first_feed) first_feed = k;
            last_feed = k;
        }
    EXPECT_TRUE(parsed.moves[first_feed].spindle_on);
    EXPECT_FALSE(parsed.moves.front().spindle_on);
    EXPECT_FALSE(parsed.moves.back().spindle_on);
    EXPECT_TRUE(parsed.moves[last_feed].spindle_on);
    // The last commands: spindle off, then only moves up or across above the stock.
    std::size_t off = p.commands.size();
    for (std::size_t i = p.commands.size(); i-- > 0;)
        if (p.commands[i].kind == CommandKind::Spindle) {
            off = i;
            break;
        }
    ASSERT_LT(off, p.commands.size());
    EXPECT_TRUE(commandBody(p, off) == "!MC0" || commandBody(p, off) == "M5");
    for (const CanonicalMove& m : parsed.moves)
        if (m.command > off) {
            EXPECT_GE(m.to_mm.z_mm, 5.0 - 1e-9);
        }
}

// A rest pass alone (a job's second program): its first moves rapid down into the
// pocket the end mill cleared, below the top face. The spindle is on before that.
TEST_P(Writers, TheSpindleRunsBeforeARapidGoesBelowTheTopFace) {
    planner::Toolpath t = test::sampleToolpath();
    t.passes.erase(t.passes.begin());
    auto& moves = t.passes[0].moves;
    ASSERT_EQ(moves.front().kind, planner::MoveKind::Rapid);
    const planner::Point3 start = moves.front().to;
    moves.insert(moves.begin() + 1, {planner::MoveKind::Rapid, {start.x_mm, start.y_mm, -0.5}});
    const Program p = write(GetParam(), t, test::egxOptions());
    const ParsedProgram parsed = parseOk(p);
    bool below = false;
    for (const CanonicalMove& m : parsed.moves)
        if (m.to_mm.z_mm < 0.0) {
            below = true;
            EXPECT_TRUE(m.spindle_on) << "move of command " << m.command << " goes below the top with the spindle off";
        }
    EXPECT_TRUE(below);
}

TEST_P(Writers, RefusesCoordinatesOutsideTheEnvelope) {
    const PostOptions o = test::egxOptions();  // work frame: x in [-100, 510], y in [-100, 307], z in [-10, 32]
    auto refuses = [&](planner::Toolpath t, const std::string& what) {
        try {
            write(GetParam(), t, o);
            ADD_FAILURE() << "accepted " << what;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("envelope"), std::string::npos) << e.what();
        }
    };
    planner::Toolpath t = test::sampleToolpath();
    t.passes[1].moves[5].to.x_mm = 510.02;
    refuses(t, "x beyond the envelope");
    t = test::sampleToolpath();
    t.passes[1].moves[5].to.z_mm = -10.5;
    refuses(t, "z under the table");
    t = test::sampleToolpath();
    t.park_mm.y_mm = -100.5;
    refuses(t, "a park position off the table");
    t = test::sampleToolpath();
    t.passes[0].safe_z_mm = 40.0;
    refuses(t, "a safe height above the Z travel");
    // On the edge is inside.
    t = test::sampleToolpath();
    t.passes[1].moves.back().to.y_mm = 307.0;
    EXPECT_NO_THROW(write(GetParam(), t, o));
    // Without an envelope nothing is written.
    PostOptions none = o;
    none.envelope_mm = {};
    EXPECT_THROW(write(GetParam(), test::sampleToolpath(), none), InputError);
}

TEST(Rml1Writer, RefusesCoordinatesOutsideTheParameterRange) {
    PostOptions o = test::egxOptions();
    o.envelope_mm = {{-1000, -1000, -100}, {1000, 1000, 100}, false};  // a big machine: only the range limits
    planner::Toolpath t = test::sampleToolpath();
    t.passes[1].moves[5].to.x_mm = 327.67;  // 32767 steps: the last one in range
    EXPECT_NO_THROW(writeRml1(t, o));
    t.passes[1].moves[5].to.x_mm = 327.68;
    try {
        writeRml1(t, o);
        ADD_FAILURE() << "accepted 32768 steps";
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("parameter range"), std::string::npos) << m;
        EXPECT_NE(m.find("pass 'fine', move 5"), std::string::npos) << m;
    }
    t = test::sampleToolpath();
    t.passes[0].moves[3].to.y_mm = -327.69;
    EXPECT_THROW(writeRml1(t, o), InputError);
    EXPECT_NO_THROW(writeGcode(t, o));  // G-code has no 16-bit limit
}

TEST_P(Writers, RefusesMalformedToolpaths) {
    const PostOptions o = test::egxOptions();
    planner::Toolpath t = test::sampleToolpath();
    t.passes[0].moves[0].kind = MoveKind::Cut;
    EXPECT_THROW(write(GetParam(), t, o), InputError);  // a pass must start with a rapid
    t = test::sampleToolpath();
    t.passes[1].moves[3].to.z_mm = std::nan("");
    EXPECT_THROW(write(GetParam(), t, o), InputError);
    t = test::sampleToolpath();
    t.passes[1].feed_mm_s = 0.0;
    EXPECT_THROW(write(GetParam(), t, o), InputError);
    t = test::sampleToolpath();
    t.passes.clear();
    EXPECT_THROW(write(GetParam(), t, o), InputError);
}

TEST(Rml1Writer, ClampsSpeedsToTheMachine) {
    PostOptions o = test::egxOptions();
    planner::Toolpath t = test::sampleToolpath();
    t.passes[1].feed_mm_s = 250.0;        // above max_feed_xy_mm_s = 100
    t.passes[1].plunge_feed_mm_s = 45.0;  // above max_feed_z_mm_s = 30
    const Program p = writeRml1(t, o);
    const ParsedProgram parsed = parseOk(p);
    for (const CanonicalMove& m : parsed.moves) {
        EXPECT_LE(m.feed_mm_s, o.machine.max_feed_xy_mm_s);
        const double len =
            std::hypot(m.to_mm.x_mm - m.from_mm.x_mm, m.to_mm.y_mm - m.from_mm.y_mm, m.to_mm.z_mm - m.from_mm.z_mm);
        if (len > 0) {
            EXPECT_LE(m.feed_mm_s * std::abs(m.to_mm.z_mm - m.from_mm.z_mm) / len, o.machine.max_feed_z_mm_s + 1e-9);
        }
    }
    EXPECT_EQ(p.passes[1].feed_mm_s, 100.0);
}

INSTANTIATE_TEST_SUITE_P(BothLanguages, Writers, ::testing::Values(Language::Rml1, Language::Gcode),
                         [](const auto& info) { return info.param == Language::Rml1 ? "Rml1" : "Gcode"; });
