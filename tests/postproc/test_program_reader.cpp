// The parsers: what they understand, where they report errors, and that bad
// bytes never crash them.

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "caustic/core/util/error.h"
#include "caustic/postproc/program_reader.h"
#include "test_support.h"

using namespace caustic;
using namespace caustic::postproc;

namespace {

ParseError firstError(Language lang, const std::string& text) {
    const ParsedProgram p = parseProgram(lang, text);
    EXPECT_FALSE(p.errors.empty()) << "no error for: " << text;
    return p.errors.empty() ? ParseError{} : p.errors.front();
}

void expectErrorAt(Language lang, const std::string& text, std::uint32_t line, std::uint32_t column,
                   const std::string& words) {
    const ParseError e = firstError(lang, text);
    EXPECT_EQ(e.at.line, line) << text << " -> " << e.describe();
    EXPECT_EQ(e.at.column, column) << text << " -> " << e.describe();
    EXPECT_NE(e.message.find(words), std::string::npos) << text << " -> " << e.describe();
}

}  // namespace

TEST(Rml1Parser, MovesSpeedsAndSpindle) {
    const ParsedProgram p = parseProgram(Language::Rml1,
                                         ";;^IN;!MC0;PA;!PZ-100,500;V10.5;VS20;!VZ4;PU;PU100,200;PD;PD300,200;"
                                         "Z300,250,-20;PR;Z10,0,5;!RC15;!MC1;W1500;Z1,2,3,4,5,6;");
    ASSERT_TRUE(p.errors.empty()) << p.errors.front().describe();
    ASSERT_EQ(p.moves.size(), 8u);
    auto at = [&](std::size_t k) { return p.moves[k].to_mm; };
    EXPECT_EQ(at(0), (planner::Point3{0, 0, 5}));  // PU: up where it is, at !VZ
    EXPECT_EQ(p.moves[0].feed_mm_s, 4.0);
    EXPECT_EQ(at(1), (planner::Point3{1, 2, 5}));  // PU 100,200 at VS
    EXPECT_EQ(p.moves[1].feed_mm_s, 20.0);
    EXPECT_EQ(at(2), (planner::Point3{1, 2, -1}));  // PD: down to !PZ's first height
    EXPECT_EQ(at(3), (planner::Point3{3, 2, -1}));
    EXPECT_EQ(at(4), (planner::Point3{3, 2.5, -0.2}));  // Z at V
    EXPECT_EQ(p.moves[4].feed_mm_s, 10.5);
    EXPECT_NEAR(at(5).x_mm, 3.1, 1e-12);  // relative
    EXPECT_NEAR(at(5).z_mm, -0.15, 1e-12);
    EXPECT_FALSE(p.moves[5].spindle_on);
    EXPECT_TRUE(p.moves[6].spindle_on);
    EXPECT_DOUBLE_EQ(p.moves[6].spindle_rpm, 30000.0);
    EXPECT_NEAR(at(7).z_mm, -0.15 + 0.03 + 0.06, 1e-12);
    EXPECT_EQ(p.moves[6].command, p.moves[7].command);  // one Z command, two moves
    // Kinds, boundaries, repeatability.
    const Program& g = p.program;
    ASSERT_EQ(g.commands.size(), 20u);
    EXPECT_EQ(g.commands[0].kind, CommandKind::Setup);  // the empty command
    EXPECT_FALSE(g.commands[2].repeatable);             // ^IN
    EXPECT_EQ(commandBody(g, 13), "Z300,250,-20");
    EXPECT_EQ(g.commands[13].kind, CommandKind::Cut);
    EXPECT_TRUE(g.commands[13].repeatable);
    EXPECT_FALSE(g.commands[15].repeatable);  // a relative move
    EXPECT_EQ(g.commands[18].kind, CommandKind::Dwell);
    EXPECT_TRUE(p.final_state.spindle_on);
    EXPECT_FALSE(p.final_state.absolute);
}

TEST(Rml1Parser, ReportsLineAndColumn) {
    expectErrorAt(Language::Rml1, "PA;\nZ10,20,30;\nQQ5;\n", 3, 1, "unknown RML-1 command 'QQ'");
    expectErrorAt(Language::Rml1, "PA;\n  Z10,2x0,30;", 2, 8, "expected ','");
    expectErrorAt(Language::Rml1, "Z10,20;", 1, 1, "x,y,z triples");
    expectErrorAt(Language::Rml1, "Z10,20,5.5;", 1, 8, "not an integer");
    expectErrorAt(Language::Rml1, "Z10,40000,5;", 1, 5, "parameter range");
    expectErrorAt(Language::Rml1, "Z10,-32769,5;", 1, 5, "parameter range");
    expectErrorAt(Language::Rml1, "Z1,1,1;V0;", 1, 9, "speed");
    expectErrorAt(Language::Rml1, "!MC2;", 1, 4, "!MC takes 0");
    expectErrorAt(Language::Rml1, "!RC16;", 1, 4, "spindle speed code 1..15");
    expectErrorAt(Language::Rml1, "Z10,,5;", 1, 5, "expected a number");
    expectErrorAt(Language::Rml1, "Z10,20,", 1, 1, "truncated");
    expectErrorAt(Language::Rml1, "PA;\nZ1,2,3;\nZ10,20,3", 3, 1, "truncated");
    expectErrorAt(Language::Rml1, "z1,2,3;", 1, 1, "lower-case");
    expectErrorAt(Language::Rml1, "PA;Z1,2,3\xc3\xa9;", 1, 10, "non-ASCII byte 0xC3");
    expectErrorAt(Language::Rml1, "PA;\x1b.K;", 1, 4, "device-control escape");
    expectErrorAt(Language::Rml1, "PA;Z1,2,30000000000000000000;", 1, 9, "more digits");
    // Blank lines, CR LF and spaces between commands are fine.
    EXPECT_TRUE(parseProgram(Language::Rml1, "PA;\r\n\r\n  Z 1, 2, 3 ;\r\n").errors.empty());
    EXPECT_TRUE(parseProgram(Language::Rml1, "").errors.empty());
    EXPECT_TRUE(parseProgram(Language::Rml1, " \n ").errors.empty());
}

TEST(GcodeParser, MovesModesAndSpindle) {
    const ParsedProgram p =
        parseProgram(Language::Gcode,
                     "%\n(header)\nN10 G21 G90 G94 ; comment\nG17\nM5\nG0 Z5\nS12000 M3\nG4 P1.5\n"
                     "G1 X1 Y2 Z-0.5 F120\nX2\nG91 G1 Y1\nG90\ng0 x0 y0 z10\nG20\nG0 X1\nG21\nM2\n");
    ASSERT_TRUE(p.errors.empty()) << p.errors.front().describe();
    ASSERT_EQ(p.moves.size(), 6u);
    EXPECT_EQ(p.moves[0].motion, Motion::Rapid);
    EXPECT_EQ(p.moves[0].to_mm, (planner::Point3{0, 0, 5}));
    EXPECT_FALSE(p.moves[0].spindle_on);
    EXPECT_EQ(p.moves[1].motion, Motion::Feed);
    EXPECT_DOUBLE_EQ(p.moves[1].feed_mm_s, 2.0);
    EXPECT_TRUE(p.moves[1].spindle_on);
    EXPECT_DOUBLE_EQ(p.moves[1].spindle_rpm, 12000.0);
    EXPECT_EQ(p.moves[2].to_mm, (planner::Point3{2, 2, -0.5}));  // modal G1
    EXPECT_EQ(p.moves[3].to_mm, (planner::Point3{2, 3, -0.5}));  // relative
    EXPECT_EQ(p.moves[4].to_mm, (planner::Point3{0, 0, 10}));    // lower-case words
    EXPECT_DOUBLE_EQ(p.moves[5].to_mm.x_mm, 25.4);               // inches
    const Program& g = p.program;
    EXPECT_EQ(g.commands[0].kind, CommandKind::Comment);
    EXPECT_EQ(g.commands[1].kind, CommandKind::Comment);
    EXPECT_EQ(g.commands[2].kind, CommandKind::Setup);
    EXPECT_EQ(g.commands[7].kind, CommandKind::Dwell);
    EXPECT_EQ(g.commands[8].kind, CommandKind::Cut);
    EXPECT_FALSE(g.commands[10].repeatable);
    EXPECT_EQ(g.commands.back().kind, CommandKind::End);
    EXPECT_TRUE(p.final_state.ended);
    EXPECT_FALSE(p.final_state.spindle_on);
}

TEST(GcodeParser, ReportsLineAndColumn) {
    expectErrorAt(Language::Gcode, "G21\nG2 X1 Y1 I1\n", 2, 1, "arcs (G2)");
    expectErrorAt(Language::Gcode, "G21\nG1 X1 F0\n", 2, 7, "feed F must be > 0");
    expectErrorAt(Language::Gcode, "G1 X1\n", 1, 1, "no feed rate");
    expectErrorAt(Language::Gcode, "G0 X1 X2\n", 1, 7, "X twice");
    expectErrorAt(Language::Gcode, "G0 G1 X1\n", 1, 4, "two motion");
    expectErrorAt(Language::Gcode, "G0 X1e5\n", 1, 6, "unsupported word 'E'");
    expectErrorAt(Language::Gcode, "G0 X99999999\n", 1, 5, "out of range");
    expectErrorAt(Language::Gcode, "G0 X\n", 1, 5, "without a number");
    expectErrorAt(Language::Gcode, "M4 S1000\n", 1, 1, "M4");
    expectErrorAt(Language::Gcode, "T1 M6\n", 1, 1, "unsupported word 'T'");
    expectErrorAt(Language::Gcode, "G0 X1 (open\n", 1, 7, "comment without ')'");
    expectErrorAt(Language::Gcode, "G0 X1\nG0 Y\xff\n", 2, 5, "non-ASCII byte 0xFF");
    expectErrorAt(Language::Gcode, "G0 X1\n$H\n", 2, 1, "grbl system command");
    expectErrorAt(Language::Gcode, "G4\n", 1, 1, "G4 without P");
    expectErrorAt(Language::Gcode, "G38.2 Z-1\n", 1, 1, "unsupported G-code G38.2");
    // A last line without its newline is still a block.
    const ParsedProgram p = parseProgram(Language::Gcode, "G0 X1\nG0 Y2");
    EXPECT_TRUE(p.errors.empty());
    EXPECT_EQ(p.moves.size(), 2u);
}

TEST(ProgramReader, ErrorsCollectAndBadCommandsChangeNothing) {
    const ParsedProgram p = parseProgram(Language::Rml1, "PA;Z1,2,3;QQ;Z4,5;V-1;Z7,8,9;");
    ASSERT_EQ(p.errors.size(), 3u);
    EXPECT_EQ(p.errors[1].at.column, 14u);
    ASSERT_EQ(p.moves.size(), 2u);
    EXPECT_EQ(p.moves[1].from_mm, (planner::Point3{0.01, 0.02, 0.03}));
    EXPECT_EQ(p.moves[1].command, 5u);
    ReadOptions few;
    few.max_errors = 2;
    EXPECT_EQ(parseProgram(Language::Rml1, "QQ;QQ;QQ;QQ;", few).errors.size(), 2u);
}

TEST(ProgramReader, OneCommandAtATimeEqualsTheWholeFile) {
    const std::string text = "PA;!PZ0,300;!VZ5;PU;V4;Z100,200,-30;!RC3;!MC1;Z150,200,-35;PU200,0;!MC0;";
    const ParsedProgram whole = parseProgram(Language::Rml1, text);
    ASSERT_TRUE(whole.errors.empty());
    ProgramReader reader(Language::Rml1);
    std::vector<CanonicalMove> moves;
    std::string buffer;
    std::size_t commands = 0;
    for (char c : text) {  // a byte at a time, as a device receives them
        buffer += c;
        const std::size_t end = commandEnd(Language::Rml1, buffer);
        if (end == std::string::npos) continue;
        const ReadCommand r = reader.execute(std::string_view(buffer).substr(0, end), moves);
        EXPECT_TRUE(r.ok) << r.error.describe();
        EXPECT_EQ(r.command.kind, whole.program.commands[commands].kind);
        buffer.erase(0, end);
        ++commands;
    }
    EXPECT_EQ(commands, whole.program.commands.size());
    ASSERT_EQ(moves.size(), whole.moves.size());
    for (std::size_t k = 0; k < moves.size(); ++k) {
        EXPECT_EQ(moves[k].to_mm, whole.moves[k].to_mm);
        EXPECT_EQ(moves[k].command, whole.moves[k].command);
        EXPECT_EQ(moves[k].spindle_on, whole.moves[k].spindle_on);
    }
    EXPECT_EQ(reader.state().position_mm, whole.final_state.position_mm);
    // A bad command in the stream comes back with its reason and changes nothing.
    const planner::Point3 before = reader.state().position_mm;
    const ReadCommand bad = reader.execute("Z1,2;", moves, {100, 7, 3});
    EXPECT_FALSE(bad.ok);
    EXPECT_EQ(bad.error.at.line, 7u);
    EXPECT_EQ(bad.error.at.column, 3u);
    EXPECT_EQ(reader.state().position_mm, before);
}

TEST(ProgramReader, GarbageNeverCrashes) {
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> byte(0, 255), len(0, 400);
    const std::string alphabet = "ZPUDAVSRGMXYF!^;,.-+0123456789 \n\r()%";
    std::uniform_int_distribution<std::size_t> pick(0, alphabet.size() - 1);
    for (int trial = 0; trial < 3000; ++trial) {
        std::string s;
        const int n = len(rng);
        for (int i = 0; i < n; ++i) s += (trial % 2) ? static_cast<char>(byte(rng)) : alphabet[pick(rng)];
        for (Language lang : {Language::Rml1, Language::Gcode}) {
            const ParsedProgram p = parseProgram(lang, s);
            std::uint64_t at = 0;
            for (const Command& c : p.program.commands) {
                ASSERT_EQ(c.offset, at);
                at += c.length;
            }
            ASSERT_EQ(at, s.size());
            for (const ParseError& e : p.errors) {
                ASSERT_GE(e.at.line, 1u);
                ASSERT_LE(e.at.offset, s.size());
            }
        }
    }
}

TEST(ProgramReader, FilesAndTheirLanguage) {
    test::TempDir dir;
    EXPECT_EQ(languageOfFile("job.rml"), Language::Rml1);
    EXPECT_EQ(languageOfFile("JOB.NC"), Language::Gcode);
    EXPECT_THROW(languageOfFile("job.txt"), InputError);
    test::writeBytes(dir / "bad.rml", "PA;\nZ1,2,3;\nZ1,2;\n");
    try {
        readProgramFile(dir / "bad.rml", Language::Rml1);
        ADD_FAILURE();
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("bad.rml: line 3, column 1"), std::string::npos) << e.what();
    }
    EXPECT_THROW(readProgramFile(dir / "missing.rml", Language::Rml1), InputError);
}
