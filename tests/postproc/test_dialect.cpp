// The machine dialects: what each canonical call spells, read back by postproc's
// reader to what was asked, and RML-1's spindle table.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "caustic/core/util/error.h"
#include "caustic/postproc/dialect.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::postproc {
namespace {

// Runs `commands` (bodies) through the reader of `d`'s language, each terminated as the writer does.
MachineState run(const Dialect& d, const std::vector<std::string>& bodies, std::vector<CanonicalMove>& moves) {
    ReadOptions ro;
    ProgramReader reader(d.language(), ro);
    for (const std::string& b : bodies) {
        std::string text = b;
        d.terminate(text, true);
        const ReadCommand r = reader.execute(text, moves);
        EXPECT_TRUE(r.ok) << d.name() << ": " << b << ": " << r.error.describe();
    }
    return reader.state();
}

class Dialects : public ::testing::TestWithParam<Language> {};

TEST_P(Dialects, StraightMovesReadBackToTheirPoint) {
    const planner::Machine m;
    const auto d = makeDialect(GetParam(), m);
    EXPECT_EQ(d->language(), GetParam());
    std::vector<std::string> bodies;
    for (const DialectCommand& c : d->begin(500, 20.0)) bodies.push_back(c.body);
    const double v = d->speedAsWritten(12.34);
    EXPECT_LE(v, 12.34);
    EXPECT_GT(v, 12.34 - 0.1);
    if (const auto s = d->speed(v)) bodies.push_back(*s);
    for (const DialectCommand& c : d->spindleOn(15000, false, 1.0)) bodies.push_back(c.body);
    const StepPoint a{1234, -567, -89}, b{1300, -567, -100};
    std::string s;
    ModalPosition was{{0, 0, 500}, false, true};
    d->straight(s, CommandKind::Cut, a, was, v);
    bodies.push_back(s);
    s.clear();
    d->straight(s, CommandKind::Cut, b, ModalPosition{a, true, true}, std::nullopt);  // only X and Z change
    bodies.push_back(s);
    std::vector<CanonicalMove> moves;
    const MachineState st = run(*d, bodies, moves);
    const double step = d->stepMm();
    ASSERT_GE(moves.size(), 2u);
    EXPECT_NEAR(moves[moves.size() - 2].to_mm.x_mm, a.x * step, 1e-9);
    EXPECT_NEAR(moves[moves.size() - 2].to_mm.y_mm, a.y * step, 1e-9);
    EXPECT_NEAR(moves[moves.size() - 2].to_mm.z_mm, a.z * step, 1e-9);
    EXPECT_NEAR(moves.back().to_mm.x_mm, b.x * step, 1e-9);
    EXPECT_NEAR(moves.back().to_mm.y_mm, b.y * step, 1e-9);
    EXPECT_NEAR(moves.back().to_mm.z_mm, b.z * step, 1e-9);
    EXPECT_NEAR(moves.back().feed_mm_s, v, 1e-9);
    EXPECT_TRUE(st.spindle_on);
    EXPECT_NEAR(st.spindle_rpm, d->rpmAsWritten(15000), 1e-9);
    // Off again.
    std::vector<CanonicalMove> none;
    EXPECT_FALSE(run(*d, {d->spindleOff()}, none).spindle_on);
}

TEST_P(Dialects, RaiseAndStopLeavesTheToolUpAndTheSpindleOff) {
    const planner::Machine m;
    const auto d = makeDialect(GetParam(), m);
    std::vector<std::string> bodies = {};
    for (const DialectCommand& c : d->spindleOn(12000, false, 0.0)) bodies.push_back(c.body);
    std::vector<CanonicalMove> moves;
    ReadOptions ro;
    ProgramReader reader(d->language(), ro);
    for (const std::string& b : bodies) {
        std::string t = b;
        d->terminate(t, true);
        ASSERT_TRUE(reader.execute(t, moves).ok) << b;
    }
    for (const std::string& c : d->raiseAndStop(7.5)) {
        if (c == "$X") continue;  // grbl's unlock is no G-code
        ASSERT_TRUE(reader.execute(c, moves).ok) << c;
    }
    EXPECT_FALSE(reader.state().spindle_on);
    EXPECT_NEAR(reader.state().position_mm.z_mm, 7.5, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Languages, Dialects, ::testing::Values(Language::Rml1, Language::Gcode));

TEST(Dialect, RmlSpindleTable) {
    const planner::Machine m;
    EXPECT_EQ(rmlSpindleCode(m, 8000), 1);
    EXPECT_EQ(rmlSpindleCode(m, 30000), 15);
    EXPECT_EQ(rmlSpindleCode(m, 1000), 1);
    EXPECT_EQ(rmlSpindleCode(m, 99999), 15);
    EXPECT_EQ(rmlSpindleCode(m, 19000), 8);  // halfway: 1 + 7
    for (int c = 1; c <= 15; ++c) EXPECT_EQ(rmlSpindleCode(m, rpmFromRmlSpindleCode(m, c)), c);
}

TEST(Dialect, MachineUnits) {
    planner::Machine m;
    EXPECT_DOUBLE_EQ(planner::programStepMm(m, Language::Rml1), 0.01);
    m.resolution_mm = 0.001;
    EXPECT_DOUBLE_EQ(makeDialect(Language::Gcode, m)->stepMm(), 0.001);
    EXPECT_TRUE(makeDialect(Language::Rml1, m)->stepRange().has_value());
    EXPECT_FALSE(makeDialect(Language::Gcode, m)->stepRange().has_value());
    m.resolution_mm = 1.0 / 3.0;
    EXPECT_THROW(makeDialect(Language::Gcode, m), InputError);
}

}  // namespace
}  // namespace caustic::postproc
