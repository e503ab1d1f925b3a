#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/machine_config.h"
#include "test_support.h"

using namespace caustic;
using caustic::test::TempDir;
using caustic::test::writeBytes;

namespace {
const std::filesystem::path kConfigs = std::filesystem::path(CAUSTIC_SOURCE_DIR) / "configs";

using test::inputErrorOf;
}  // namespace

TEST(MachineConfig, ShippedFilesEqualTheBuiltInDefaults) {
    const planner::Machine m = pipeline::readMachine(kConfigs / "machines/egx-600.toml");
    const planner::Machine d;
    EXPECT_EQ(m.name, d.name);
    EXPECT_EQ(m.language, d.language);
    EXPECT_EQ(m.envelope_x_mm, 610.0);
    EXPECT_EQ(m.envelope_y_mm, 407.0);
    EXPECT_EQ(m.envelope_z_mm, 42.0);
    EXPECT_EQ(m.resolution_mm, 0.01);
    EXPECT_EQ(m.baud_rate, 9600);
    EXPECT_EQ(m.rml_min, -32768);
    EXPECT_EQ(m.rml_max, 32767);
    EXPECT_EQ(m.max_feed_xy_mm_s, d.max_feed_xy_mm_s);
    EXPECT_EQ(m.max_feed_z_mm_s, d.max_feed_z_mm_s);
    EXPECT_EQ(m.rapid_xy_mm_s, d.rapid_xy_mm_s);
    EXPECT_EQ(m.rapid_z_mm_s, d.rapid_z_mm_s);
    EXPECT_EQ(m.acceleration_mm_s2, d.acceleration_mm_s2);
    EXPECT_EQ(m.junction_deviation_mm, d.junction_deviation_mm);
    EXPECT_EQ(m.frame_bits, d.frame_bits);
    EXPECT_EQ(m.rml_steps_per_mm, d.rml_steps_per_mm);
    EXPECT_EQ(m.spindle_min_rpm, d.spindle_min_rpm);
    EXPECT_EQ(m.spindle_max_rpm, d.spindle_max_rpm);
    EXPECT_EQ(m.rml_rc_min, d.rml_rc_min);
    EXPECT_EQ(m.rml_rc_max, d.rml_rc_max);
    EXPECT_EQ(m.safe_z_mm, d.safe_z_mm);
    EXPECT_EQ(m.mechanical_step_xy_mm, d.mechanical_step_xy_mm);
    EXPECT_EQ(m.mechanical_step_z_mm, d.mechanical_step_z_mm);

    const planner::Tool t = pipeline::readTool(kConfigs / "tools/c2-171-010k.toml");
    const planner::Tool dt;
    EXPECT_EQ(t.name, dt.name);
    EXPECT_EQ(t.shape, planner::CutterShape::Cone);
    EXPECT_EQ(t.tip_diameter_mm, 0.13);
    EXPECT_EQ(t.shank_diameter_mm, 4.36);
    EXPECT_NEAR(t.cone_angle_rad, dt.cone_angle_rad, 1e-15);
    EXPECT_EQ(t.draft.stepover_mm, 0.16);
    EXPECT_EQ(t.draft.max_layer_mm, 2.0);
    EXPECT_EQ(t.draft.leave_mm, 0.2);
    EXPECT_EQ(t.fine.stepover_mm, 0.02);
    EXPECT_EQ(t.draft.feed_mm_s, dt.draft.feed_mm_s);
    EXPECT_EQ(t.fine.feed_mm_s, dt.fine.feed_mm_s);
    EXPECT_EQ(t.draft.plunge_feed_mm_s, dt.draft.plunge_feed_mm_s);
    EXPECT_EQ(t.fine.plunge_feed_mm_s, dt.fine.plunge_feed_mm_s);
    EXPECT_EQ(t.draft.spindle_rpm, dt.draft.spindle_rpm);
    EXPECT_EQ(t.fine.spindle_rpm, dt.fine.spindle_rpm);

    const planner::Stock s = pipeline::readStock(kConfigs / "stock/pmma-100x100x10.toml", m);
    const planner::Stock ds;
    EXPECT_EQ(s.name, ds.name);
    EXPECT_EQ(s.size_x_mm, ds.size_x_mm);
    EXPECT_EQ(s.size_y_mm, ds.size_y_mm);
    EXPECT_EQ(s.thickness_mm, ds.thickness_mm);
    EXPECT_EQ(s.table_x_mm, ds.table_x_mm);
    EXPECT_EQ(s.table_y_mm, ds.table_y_mm);
}

TEST(MachineConfig, EveryShippedMachineLoadsWithItsLattice) {
    for (const auto& e : std::filesystem::directory_iterator(kConfigs / "machines"))
        EXPECT_NO_THROW(pipeline::readMachine(e.path())) << e.path();
    // The EGX-600: RML-1 and G-code at 0.01 mm over a 0.0025 mm drive step.
    const planner::Machine egx = pipeline::readMachine(kConfigs / "machines/egx-600.toml");
    EXPECT_DOUBLE_EQ(planner::machineLattice(egx, planner::Language::Rml1).xy_mm, 0.01);
    EXPECT_DOUBLE_EQ(planner::machineLattice(egx, planner::Language::Gcode).z_mm, 0.01);
    // The grbl mill: G-code at 0.001 mm, but it stands only on its 0.004 mm steps.
    const planner::Machine grbl = pipeline::readMachine(kConfigs / "machines/grbl-250.toml");
    EXPECT_EQ(grbl.language, planner::Language::Gcode);
    EXPECT_DOUBLE_EQ(planner::machineLattice(grbl, planner::Language::Gcode).xy_mm, 0.004);
    EXPECT_DOUBLE_EQ(planner::machineLattice(grbl, planner::Language::Gcode).z_mm, 0.004);
}

TEST(MachineConfig, EveryShippedToolAndStockLoads) {
    const planner::Machine m = pipeline::readMachine(kConfigs / "machines/egx-600.toml");
    for (const auto& e : std::filesystem::directory_iterator(kConfigs / "tools"))
        EXPECT_NO_THROW(pipeline::readTool(e.path())) << e.path();
    for (const auto& e : std::filesystem::directory_iterator(kConfigs / "stock"))
        EXPECT_NO_THROW(pipeline::readStock(e.path(), m)) << e.path();
}

TEST(MachineConfig, UnknownKeysAndTablesNameTheKeyAndTheFile) {
    TempDir dir;
    writeBytes(dir / "m.toml", "[machine]\nbaud = 9600\n");
    std::string e = inputErrorOf([&] { pipeline::readMachine(dir / "m.toml"); });
    EXPECT_NE(e.find("m.toml"), std::string::npos) << e;
    EXPECT_NE(e.find("machine.baud"), std::string::npos) << e;
    writeBytes(dir / "t.toml", "[tool]\ncone_angle_deg = 30\n[finish]\nfeed_mm_s = 3\n");
    e = inputErrorOf([&] { pipeline::readTool(dir / "t.toml"); });
    EXPECT_NE(e.find("[finish]"), std::string::npos) << e;
    writeBytes(dir / "t2.toml", "[tool]\ncone_angle_deg = 30\n[fine]\nleave_mm = 0.1\n");
    e = inputErrorOf([&] { pipeline::readTool(dir / "t2.toml"); });
    EXPECT_NE(e.find("fine.leave_mm"), std::string::npos) << e;
    writeBytes(dir / "s.toml", "[stock]\nsize_z_mm = 3\n");
    e = inputErrorOf([&] { pipeline::readStock(dir / "s.toml", planner::Machine{}); });
    EXPECT_NE(e.find("stock.size_z_mm"), std::string::npos) << e;
}

TEST(MachineConfig, BadValuesAreRejected) {
    TempDir dir;
    auto toolError = [&](const std::string& body) {
        writeBytes(dir / "t.toml", body);
        return inputErrorOf([&] { pipeline::readTool(dir / "t.toml"); });
    };
    EXPECT_NE(toolError("[tool]\nshape = \"cone\"\n").find("cone_angle_deg"), std::string::npos);
    EXPECT_NE(toolError("[tool]\ncone_angle_deg = 30\ntip_diameter_mm = 5\n").find("wider than its shank"),
              std::string::npos);
    EXPECT_NE(toolError("[tool]\ncone_angle_deg = 30\n[fine]\nstepover_mm = 0\n").find("fine.stepover_mm"),
              std::string::npos);
    EXPECT_NE(toolError("[tool]\ncone_angle_deg = 30\n[draft]\nstepover_mm = -0.1\n").find("draft.stepover_mm"),
              std::string::npos);
    EXPECT_NE(toolError("[tool]\ncone_angle_deg = \"thirty\"\n").find("must be a number"), std::string::npos);
    EXPECT_NE(toolError("[tool]\nshape = \"ball\"\ntip_diameter_mm = 1\nflute_length_mm = 0.2\n").find("ball"),
              std::string::npos);
    EXPECT_NE(toolError("[tool]\nshape = \"drill\"\n").find("tool.shape"), std::string::npos);

    writeBytes(dir / "m.toml", "[machine]\nrml_min = 5\nrml_max = 5\n");
    EXPECT_NE(inputErrorOf([&] { pipeline::readMachine(dir / "m.toml"); }).find("rml_min"), std::string::npos);
    writeBytes(dir / "m2.toml", "[machine]\nacceleration_mm_s2 = 0\n");
    EXPECT_NE(inputErrorOf([&] { pipeline::readMachine(dir / "m2.toml"); }).find("acceleration_mm_s2"),
              std::string::npos);
    writeBytes(dir / "s.toml", "[stock]\ntable_x_mm = 600\n");
    EXPECT_NE(inputErrorOf([&] { pipeline::readStock(dir / "s.toml", planner::Machine{}); }).find("envelope"),
              std::string::npos);
    writeBytes(dir / "s2.toml", "[stock]\nthickness_mm = 40\n");
    EXPECT_NE(inputErrorOf([&] { pipeline::readStock(dir / "s2.toml", planner::Machine{}); }).find("Z travel"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { pipeline::readMachine(dir / "missing.toml"); }).find("missing.toml"),
              std::string::npos);
    writeBytes(dir / "bad.toml", "[machine\n");
    EXPECT_NE(inputErrorOf([&] { pipeline::readMachine(dir / "bad.toml"); }).find("bad.toml:"), std::string::npos);
}

TEST(MachineConfig, LanguageIsTyped) {
    TempDir dir;
    writeBytes(dir / "g.toml", "[machine]\nlanguage = \"gcode\"\n");
    EXPECT_EQ(pipeline::readMachine(dir / "g.toml").language, planner::Language::Gcode);
    writeBytes(dir / "r.toml", "[machine]\nlanguage = \"rml\"\n");
    EXPECT_EQ(pipeline::readMachine(dir / "r.toml").language, planner::Language::Rml1);
    writeBytes(dir / "x.toml", "[machine]\nlanguage = \"hpgl\"\n");
    EXPECT_EQ(inputErrorOf([&] { pipeline::readMachine(dir / "x.toml"); }),
              (dir / "x.toml").string() + ": machine.language must be \"rml\" or \"gcode\", got \"hpgl\"");
    for (planner::Language l : {planner::Language::Rml1, planner::Language::Gcode})
        EXPECT_EQ(planner::parseLanguage(planner::toString(l), "x"), l);
}
