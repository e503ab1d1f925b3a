#include <gtest/gtest.h>

#include <cmath>

#include "caustic/core/util/error.h"
#include "caustic/planner/cutter.h"
#include "caustic/planner/machine.h"

using namespace caustic::planner;

TEST(Machine, LinkRate) {
    const Machine m;
    EXPECT_DOUBLE_EQ(linkBytesPerSecond(m), 960.0);
    EXPECT_NO_THROW(validate(m, "default"));
}

TEST(Cutter, ProfilesHaveTheirClosedForms) {
    Tool cone;
    cone.cone_angle_rad = M_PI / 3;  // 60 deg: flank rises 1/tan(30 deg) per mm
    EXPECT_EQ(profileHeight(cone, 0.0), 0.0);
    EXPECT_EQ(profileHeight(cone, 0.065), 0.0);
    EXPECT_NEAR(profileHeight(cone, 1.065), std::sqrt(3.0), 1e-12);
    EXPECT_TRUE(std::isinf(profileHeight(cone, 2.19)));
    EXPECT_DOUBLE_EQ(footprintRadius(cone), 2.18);

    Tool ball;
    ball.shape = CutterShape::BallEnd;
    ball.tip_diameter_mm = 2.0;
    ball.shank_diameter_mm = 3.0;
    ball.flute_length_mm = 4.0;
    EXPECT_NEAR(profileHeight(ball, 0.6), 1.0 - 0.8, 1e-12);
    EXPECT_EQ(profileHeight(ball, 1.2), 4.0);  // the shank's shoulder
    Tool flat = ball;
    flat.shape = CutterShape::FlatEnd;
    EXPECT_EQ(profileHeight(flat, 0.99), 0.0);
    EXPECT_EQ(profileHeight(flat, 1.01), 4.0);
}

TEST(Cutter, CuspHeightClosedForm) {
    Tool cone;
    cone.cone_angle_rad = M_PI / 3;
    // Flat ground, stepover wider than the tip: the flanks meet halfway,
    // (s/2 - tip/2) / tan(half angle) above the floor.
    EXPECT_NEAR(predictedCuspMm(cone, 0.16, 0.0), (0.08 - 0.065) * std::sqrt(3.0), 1e-6);
    EXPECT_EQ(predictedCuspMm(cone, 0.1, 0.0), 0.0);
    // A ball: R - sqrt(R^2 - (s/2)^2).
    Tool ball;
    ball.shape = CutterShape::BallEnd;
    ball.tip_diameter_mm = 1.0;
    ball.shank_diameter_mm = 3.0;
    ball.flute_length_mm = 3.0;
    EXPECT_NEAR(predictedCuspMm(ball, 0.2, 0.0, 20001), 0.5 - std::sqrt(0.25 - 0.01), 1e-6);
}

TEST(Cutter, ValidateRejectsImpossibleTools) {
    Tool t;
    t.tip_diameter_mm = 5.0;
    EXPECT_THROW(validate(t, "t"), caustic::InputError);
    t = Tool{};
    t.cone_angle_rad = std::nan("");
    EXPECT_THROW(validate(t, "t"), caustic::InputError);
    t = Tool{};
    t.fine.stepover_mm = 0.0;
    EXPECT_THROW(validate(t, "t"), caustic::InputError);
    EXPECT_NO_THROW(validate(Tool{}, "t"));
}

TEST(MachineLattice, CommonMultipleOfTheProgramUnitAndTheDriveStep) {
    Machine m;
    m.language = Language::Gcode;
    m.resolution_mm = 0.001;
    m.mechanical_step_xy_mm = 0.004;  // 250 steps/mm
    m.mechanical_step_z_mm = 0.0125;  // 80 steps/mm: 0.0125 is not a whole number of 0.001, 0.025 is
    EXPECT_DOUBLE_EQ(machineLattice(m, Language::Gcode).xy_mm, 0.004);
    EXPECT_DOUBLE_EQ(machineLattice(m, Language::Gcode).z_mm, 0.025);
    m.mechanical_step_xy_mm = 0.0;  // not known: the program's unit
    EXPECT_DOUBLE_EQ(machineLattice(m, Language::Gcode).xy_mm, 0.001);
    m.mechanical_step_xy_mm = 0.0333;  // no common multiple up to 0.1 mm: the program's unit
    EXPECT_DOUBLE_EQ(machineLattice(m, Language::Gcode).xy_mm, 0.001);
    m.rml_steps_per_mm = 40;  // RML-1 at 0.025 mm over a 0.004 mm step: 0.1 mm
    m.mechanical_step_xy_mm = 0.004;
    EXPECT_DOUBLE_EQ(machineLattice(m, Language::Rml1).xy_mm, 0.1);
    m.mechanical_step_z_mm = -0.001;
    EXPECT_THROW(validate(m, "m"), caustic::InputError);
}
