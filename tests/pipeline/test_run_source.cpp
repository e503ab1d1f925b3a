// `caustic run` under the job's light source, on the small job: the walls are
// traced a second time, a source of no size gives the collimated walls bit for
// bit, and a larger source blurs them more.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "caustic/core/simulation/metrics.h"
#include "caustic/pipeline/run.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::TempDir;

const std::string kSource = CAUSTIC_SOURCE_DIR;

bool sameBits(const Image& a, const Image& b) {
    return a.width == b.width && a.height == b.height && a.pixels.size() == b.pixels.size() &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)) == 0;
}

bool sameFigures(const ImageComparison& a, const ImageComparison& b) {
    return std::memcmp(&a.ssim, &b.ssim, sizeof(double)) == 0 &&
           std::memcmp(&a.psnr_db, &b.psnr_db, sizeof(double)) == 0;
}

TEST(RunSource, APointSourceGivesTheCollimatedWallsAndALargerOneBlursThem) {
    pipeline::RunJob job =
        pipeline::loadRunJob(kSource + "/examples/letter-f.png", kSource + "/configs/jobs/small.toml");
    ASSERT_EQ(job.design.source_deg, kSunSourceDeg);  // the small job's, as the paper's: the sun
    job.design.source_deg = 0.0;
    job.design.wave_patches = 0;  // not this test's (CliRun's small job holds it): no wave step's work
    TempDir dir;
    pipeline::StepClock clock(pipeline::kRunSteps);
    const pipeline::RunOutcome o = pipeline::runJob(job, dir.path(), clock);

    // The second look: its step, its pictures, its figures on the page and in run.json.
    ASSERT_EQ(o.steps.size(), static_cast<std::size_t>(pipeline::kRunSteps));
    EXPECT_EQ(o.steps[7].name, "simulate under the source");
    EXPECT_TRUE(std::filesystem::exists(dir / "report/source-caustic.png"));
    EXPECT_TRUE(std::filesystem::exists(dir / "report/source-milled-caustic.png"));
    EXPECT_NE(o.html.find("src=\"report/source-milled-caustic.png\""), std::string::npos);
    EXPECT_NE(o.html.find("light, 0\u00b0 vs target: PSNR / SSIM"), std::string::npos);  // the page escapes the '
    const nlohmann::json j = pipeline::runJson(o)["metrics"]["under_source"];
    EXPECT_EQ(j["source_deg"].get<double>(), 0.0);
    EXPECT_EQ(j["label"], "under the job's light, 0\u00b0");
    EXPECT_EQ(j["milled_vs_target"]["ssim"].get<double>(), o.under_source.milled_vs_target.ssim);
    EXPECT_EQ(j["caustic_vs_target"]["ssim"].get<double>(), o.under_source.designed_vs_target.ssim);

    // A source of no size: the collimated traces, bit for bit (same photons, same seed).
    const pipeline::SourceWalls& point = o.under_source;
    EXPECT_TRUE(sameBits(point.designed, o.design.trace.irradiance));
    EXPECT_TRUE(sameFigures(point.designed_vs_target, o.design.metrics.caustic_vs_target));
    EXPECT_TRUE(sameFigures(point.milled_vs_target, o.milled_vs_target));

    // The sun, then a 3 degree lamp: each wall further from its collimated self, and from the target.
    const Surface& designed = o.design.assembly.surface;
    const Image& target = o.design.target.image;
    const pipeline::SourceWalls sun =
        pipeline::traceUnderSource(designed, o.milled, o.design.trace_options, kSunSourceDeg, target);
    const pipeline::SourceWalls lamp =
        pipeline::traceUnderSource(designed, o.milled, o.design.trace_options, 3.0, target);
    EXPECT_EQ(sun.source_deg, kSunSourceDeg);
    const double designed_sun = compareToTarget(point.designed, sun.designed).ssim;
    const double designed_lamp = compareToTarget(point.designed, lamp.designed).ssim;
    const double milled_sun = compareToTarget(point.milled, sun.milled).ssim;
    const double milled_lamp = compareToTarget(point.milled, lamp.milled).ssim;
    std::printf(
        "SSIM against the collimated wall: designed %.3f (sun) %.3f (3 deg); as milled %.3f (sun) %.3f (3 deg)\n"
        "SSIM against the target: designed %.3f / %.3f / %.3f, as milled %.3f / %.3f / %.3f (0, sun, 3 deg)\n",
        designed_sun, designed_lamp, milled_sun, milled_lamp, point.designed_vs_target.ssim,
        sun.designed_vs_target.ssim, lamp.designed_vs_target.ssim, point.milled_vs_target.ssim,
        sun.milled_vs_target.ssim, lamp.milled_vs_target.ssim);
    EXPECT_LT(designed_sun, 0.99);
    EXPECT_LT(designed_lamp, designed_sun - 0.05);
    EXPECT_LT(milled_sun, 0.99);
    EXPECT_LT(milled_lamp, milled_sun - 0.05);
    EXPECT_LT(lamp.designed_vs_target.ssim, sun.designed_vs_target.ssim);
    EXPECT_LT(lamp.milled_vs_target.ssim, sun.milled_vs_target.ssim);
}

}  // namespace
}  // namespace caustic
