// The test coupon (pipeline/coupon.h): its patches throw their Gaussians, its
// programs read back and take about an hour or less, its groove and ramp, cut
// by the posted program, say what they should about the cone and the
// mechanical step, and what cannot make a coupon is refused.

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "caustic/core/util/error.h"
#include "caustic/pipeline/coupon.h"
#include "caustic/planner/swept_face.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::inputErrorOf;
using test::TempDir;

const std::string kConfigs = std::string(CAUSTIC_SOURCE_DIR) + "/configs";

const pipeline::Coupon& paperCoupon() {
    static const pipeline::Coupon k = [] {
        const pipeline::DesignJob job = pipeline::loadDesignJob(kConfigs + "/jobs/paper.toml");
        return pipeline::designCoupon(job, pipeline::readMillSetup(job.mill));
    }();
    return k;
}

// The light's mean and covariance inside a box of the wall (wall coordinates).
void moments(const TraceResult& t, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, Eigen::Vector2d& mean,
             Eigen::Matrix2d& cov) {
    const WallGrid& w = t.wall;
    double s = 0.0;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    Eigen::Matrix2d mm = Eigen::Matrix2d::Zero();
    for (int r = 0; r < t.irradiance.height; ++r)
        for (int c = 0; c < t.irradiance.width; ++c) {
            const Eigen::Vector2d x(w.origin_mm.x() + (c + 0.5) * w.pixel_mm,
                                    w.origin_mm.y() + w.heightMm() - (r + 0.5) * w.pixel_mm);
            if ((x.array() < lo.array()).any() || (x.array() > hi.array()).any()) continue;
            const double v = t.irradiance.pixels[static_cast<std::size_t>(r) * t.irradiance.width + c];
            s += v, m += v * x, mm += v * x * x.transpose();
        }
    mean = m / s;
    cov = mm / s - mean * mean.transpose();
}

TEST(Coupon, PatchesThrowTheirGaussians) {
    const pipeline::Coupon& k = paperCoupon();
    TraceOptions o = k.trace_options;
    o.photons = 2'000'000;
    const TraceResult t = tracePhotons(k.surface, o);
    ASSERT_EQ(k.spots.size(), 3u);
    for (const pipeline::CouponSpot& s : k.spots) {
        const Eigen::Vector2d e =
            3.0 * Eigen::Vector2d(std::sqrt(s.kernel.cov_mm2(0, 0)), std::sqrt(s.kernel.cov_mm2(1, 1))) +
            Eigen::Vector2d::Constant(2.0);
        Eigen::Vector2d mean;
        Eigen::Matrix2d cov;
        moments(t, s.kernel.mean_mm - e, s.kernel.mean_mm + e, mean, cov);
        EXPECT_LT((mean - s.kernel.mean_mm).norm(), 0.1) << s.name << ": mean " << mean.transpose();
        EXPECT_LT((cov - s.kernel.cov_mm2).norm() / s.kernel.cov_mm2.trace(), 0.05) << s.name << ": cov\n" << cov;
    }
    // All the light lands inside the window, a third in each spot.
    EXPECT_GT(t.accounting.on_image_power / t.accounting.traced_power, 0.97);
    // Designed on the base it is cut at: the highest point just under the block's top.
    const auto hi = *std::max_element(k.surface.thickness_mm.begin(), k.surface.thickness_mm.end());
    EXPECT_NEAR(hi, k.mill.stock.thickness_mm - 0.2, 0.05);
}

TEST(Coupon, ProgramsReadBackAndTakeAnHourOrLess) {
    const pipeline::Coupon& k = paperCoupon();
    for (const pipeline::PostedProgram* p : {&k.rml, &k.gcode}) {
        EXPECT_TRUE(p->parsed.errors.empty());
        ASSERT_FALSE(p->parsed.moves.empty());
        EXPECT_EQ(p->program.passes.size(), k.toolpath.passes.size());
        EXPECT_LE(p->estimate.time_s, 3600.0);
    }
    EXPECT_EQ(k.toolpath.passes.back().name, "test cuts");
    EXPECT_LE(k.estimate.time_s, 3600.0);
    EXPECT_GT(k.estimate.time_s, 300.0);  // a real job, not an empty one
    EXPECT_NEAR(k.rml.estimate.time_s, k.estimate.time_s, 0.05 * k.estimate.time_s);
    // The patches sit where the page says, clear of the groove and the ramp.
    EXPECT_DOUBLE_EQ(k.plan.placement.machine_x0_mm, 5.0);
    EXPECT_DOUBLE_EQ(k.plan.placement.machine_y0_mm, 9.0);
    for (const planner::TestCut& c : k.cuts)
        EXPECT_LT(c.from_mm.y_mm + 1.0, k.plan.placement.machine_y0_mm - 1.0) << c.name;
}

// In the face the posted RML-1 program cuts (swept_face.h, exact along each
// move), the groove is as wide as the cone says and the ramp has as many risers
// as the mechanical step says (0.01 mm, a machine that stands only on its
// programming unit: five; the EGX-600 file's 0.0025 mm: twenty).
TEST(Coupon, GrooveAndRampSayTheConeAndTheStep) {
    const pipeline::Coupon& k = paperCoupon();
    const double depth = k.options.groove_depth_mm, w = planner::grooveWidthMm(k.mill.tool, depth);
    std::vector<planner::TipSegment> moves;
    for (const auto& m : k.rml.parsed.moves)
        if (m.from_mm.y_mm < 7.0 && m.to_mm.y_mm < 7.0) moves.push_back({m.from_mm, m.to_mm});  // the test cuts
    planner::NodeGrid g;
    g.pixel_mm = 0.005;
    g.x0_mm = 4.0, g.y0_mm = 2.0;
    g.nx = static_cast<int>(22.0 / g.pixel_mm), g.ny = static_cast<int>(5.0 / g.pixel_mm);
    for (double step : {0.01, 0.0025}) {
        planner::SweptFaceOptions so;
        so.mechanical_step_mm = step;
        const planner::Heightmap f = planner::sweptFace(moves, k.mill.tool, g, so);
        const int gi = static_cast<int>((10.0 - g.x0_mm) / g.pixel_mm);  // across the groove at x = 10
        int cut = 0;
        for (int j = 0; j < g.ny; ++j)
            if (std::abs(g.yMm(j) - 6.0) < 1.0) cut += f.at(gi, j) < -1e-9;
        EXPECT_NEAR(cut * g.pixel_mm, w, 2 * g.pixel_mm) << step;
        const int rj = static_cast<int>(std::lround((3.0 - g.y0_mm) / g.pixel_mm - 0.5));  // along the ramp at y = 3
        std::set<long> levels;
        for (int i = 0; i < g.nx; ++i)
            if (g.xMm(i) > 5.0 && g.xMm(i) < 25.0) levels.insert(std::lround(f.at(i, rj) / step));
        EXPECT_EQ(levels.size(), static_cast<std::size_t>(std::lround(k.options.ramp_rise_mm / step)) + 1) << step;
    }
}

const pipeline::CouponPrediction& paperPrediction() {
    static const pipeline::CouponPrediction p = [] {
        pipeline::Coupon k = paperCoupon();
        k.trace_options.photons = 1'000'000;
        return pipeline::predictCoupon(k);
    }();
    return p;
}

// The designed patches keep their light in their spots; the face the program
// cuts is the designed one within the pass's rounding, and tracing it sees how
// the machine's Z moves.
TEST(Coupon, PredictionSeesTheCutFace) {
    const pipeline::Coupon& k = paperCoupon();
    const pipeline::CouponPrediction& p = paperPrediction();
    ASSERT_EQ(p.kept_designed.size(), 3u);
    for (std::size_t n = 0; n < 3; ++n) {
        EXPECT_GT(p.kept_designed[n], 0.95) << k.spots[n].name;
        EXPECT_LE(p.kept_designed[n], 1.0 + 1e-9) << k.spots[n].name;
        for (double kept : {p.kept_path[n], p.kept_unit[n]}) EXPECT_TRUE(kept >= 0.0 && kept <= 1.0 + 1e-9);
    }
    // The cut face on the patches: within the fine pass's one-sided rounding of the design.
    const Surface face = pipeline::couponMilledSurface(k, 0.0025);
    EXPECT_EQ(face.pixel_mm, 0.01);
    const Surface unit = pipeline::couponMilledSurface(k, 0.01);
    double most = 0.0;
    for (int j = 0; j < face.ny; ++j)
        for (int i = 0; i < face.nx; ++i) most = std::max(most, std::abs(double(face.at(i, j)) - unit.at(i, j)));
    EXPECT_GT(most, 0.001);        // the steps change the face
    EXPECT_LE(most, 0.01 + 1e-6);  // by at most a step of the coarser one
}

TEST(Coupon, PageAndFiguresSayHowToReadItBack) {
    const pipeline::Coupon& k = paperCoupon();
    const pipeline::CouponPrediction& p = paperPrediction();
    const std::string md = pipeline::couponPage(k, p);
    for (const char* key : {"cone_angle_deg", "mechanical_step_z_mm", "wall-1to1.png", "254 DPI", "coupon.rml",
                            "wall-as-milled-unit.png"})
        EXPECT_NE(md.find(key), std::string::npos) << key;
    const nlohmann::json j = pipeline::couponJson(k, p);
    EXPECT_NEAR(j["groove"]["expected_width_mm"].get<double>(), 0.13 + 2 * 0.5 * std::tan(15.0 * M_PI / 180.0), 1e-9);
    ASSERT_EQ(j["spots"].size(), 3u);
    EXPECT_DOUBLE_EQ(j["spots"][1]["light_kept"]["milled_unit"].get<double>(), p.kept_unit[1]);
    EXPECT_DOUBLE_EQ(j["ramp"]["to_depth_mm"].get<double>() - j["ramp"]["from_depth_mm"].get<double>(), 0.05);
}

TEST(Coupon, RefusesWhatCannotMakeOne) {
    const pipeline::DesignJob job = pipeline::loadDesignJob(std::nullopt);
    pipeline::MillSetup small;
    small.stock.name = "tiny";
    small.stock.size_x_mm = 20.0;
    EXPECT_NE(inputErrorOf([&] { pipeline::designCoupon(job, small); }).find("at least 30 x 16 mm"), std::string::npos);
    pipeline::MillSetup thin;
    thin.stock.thickness_mm = 0.6;
    EXPECT_NE(inputErrorOf([&] { pipeline::designCoupon(job, thin); }).find("too thin"), std::string::npos);
    pipeline::MillSetup flat;
    flat.tool.shape = planner::CutterShape::FlatEnd;
    flat.tool.flute_length_mm = 5.0;
    EXPECT_NE(inputErrorOf([&] { pipeline::designCoupon(job, flat); }).find("not a cone"), std::string::npos);
}

}  // namespace
}  // namespace caustic
