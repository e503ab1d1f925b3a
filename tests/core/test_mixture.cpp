// The mixture's file and pictures: JSON round trip and refusals, the rendering's
// moments against the closed form.

#include <gtest/gtest.h>

#include <cmath>

#include "caustic/core/decomposition/mixture_render.h"
#include "caustic/core/io/mixture_io.h"
#include "caustic/core/util/error.h"
#include "test_support.h"

namespace caustic {
namespace {

GaussianMixture sample() {
    GaussianMixture m;
    m.width_mm = 40.0;
    m.height_mm = 30.0;
    Eigen::Matrix2d c;
    c << 2.0, 0.5, 0.5, 1.0;
    m.gaussians.push_back({0.25, Eigen::Vector2d(12.5, 7.25), c});
    m.gaussians.push_back({0.75, Eigen::Vector2d(30.0, 20.0), 0.3 * Eigen::Matrix2d::Identity()});
    return m;
}

TEST(MixtureIo, JsonRoundTripIsExact) {
    test::TempDir dir;
    const GaussianMixture m = sample();
    writeJson(dir / "m.json", mixtureToJson(m));
    const GaussianMixture back = readMixture(dir / "m.json");
    EXPECT_EQ(back.width_mm, m.width_mm);
    EXPECT_EQ(back.height_mm, m.height_mm);
    ASSERT_EQ(back.gaussians.size(), 2u);
    for (int j = 0; j < 2; ++j) {
        EXPECT_EQ(back.gaussians[j].weight, m.gaussians[j].weight);
        EXPECT_EQ(back.gaussians[j].mean_mm, m.gaussians[j].mean_mm);
        EXPECT_EQ(back.gaussians[j].cov_mm2, m.gaussians[j].cov_mm2);
    }
}

TEST(MixtureIo, RefusesBadFiles) {
    const nlohmann::json good = mixtureToJson(sample());
    auto expectBad = [&](auto tweak, const std::string& fragment) {
        nlohmann::json j = good;
        tweak(j);
        try {
            mixtureFromJson(j, "m.json");
            FAIL() << "accepted: " << j.dump();
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("m.json"), std::string::npos) << e.what();
        }
    };
    expectBad([](nlohmann::json& j) { j.erase("width_mm"); }, "width_mm");
    expectBad([](nlohmann::json& j) { j["gaussians"] = nlohmann::json::array(); }, "gaussians");
    expectBad([](nlohmann::json& j) { j["gaussians"][0]["weight"] = -1.0; }, "weight");
    expectBad([](nlohmann::json& j) { j["gaussians"][1]["mean_mm"] = {1.0}; }, "mean_mm");
    expectBad([](nlohmann::json& j) { j["gaussians"][0]["cov_mm2"] = {{1.0, 2.0}, {2.0, 1.0}}; }, "positive definite");
    expectBad([](nlohmann::json& j) { j["gaussians"][0]["cov_mm2"] = {{1.0, 0.5}, {0.0, 1.0}}; }, "symmetric");
    expectBad([](nlohmann::json& j) { j["gaussians"][0]["cov_mm2"][0][0] = "big"; }, "not a number");
    test::TempDir dir;
    test::writeBytes(dir / "broken.json", "{\"width_mm\": 4");
    EXPECT_THROW(readMixture(dir / "broken.json"), InputError);
    EXPECT_THROW(readMixture(dir / "absent.json"), InputError);
}

TEST(MixtureRender, OneKernelHasItsMeanCovarianceAndFlux) {
    // Light binned into pixels and placed at their centres has the kernel's
    // mean and its covariance plus the pixel's box variance p^2 / 12 (Sheppard's
    // correction); the widened kernel sampled at the centres has the same.
    const Target grid = makeTarget(Image(120, 80, 1.0f), 60.0);  // 0.5 mm pixels
    const double p = grid.pixelMm();
    GaussianMixture m;
    m.width_mm = grid.width_mm;
    m.height_mm = grid.height_mm;
    Eigen::Matrix2d c;
    c << 9.0, 2.0, 2.0, 4.0;
    m.gaussians.push_back({1.0, Eigen::Vector2d(31.3, 18.7), c});
    const Image r = renderMixture(m, grid);
    double s = 0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int row = 0; row < r.height; ++row)
        for (int col = 0; col < r.width; ++col) {
            const double v = r.at(col, row);
            const Eigen::Vector2d x = grid.pixelCentreMm(col, row);
            s += v;
            mean += v * x;
            cov += v * x * x.transpose();
        }
    mean /= s;
    cov = cov / s - mean * mean.transpose();
    EXPECT_NEAR(s, 1.0, 1e-4);
    EXPECT_NEAR((mean - m.gaussians[0].mean_mm).norm(), 0.0, 1e-4);
    const Eigen::Matrix2d expected = c + Eigen::Matrix2d::Identity() * (p * p / 12.0);
    EXPECT_LT((cov - expected).norm() / expected.norm(), 1e-4);  // forgetting p^2/12 is a 2e-3 error
}

TEST(MixtureRender, LightOutsideTheTargetIsNotCounted) {
    const Target grid = makeTarget(Image(100, 100, 1.0f), 50.0);
    GaussianMixture m;
    m.gaussians.push_back({1.0, Eigen::Vector2d(0.0, 25.0), Eigen::Matrix2d::Identity()});  // on the left edge
    EXPECT_NEAR(sum(renderMixture(m, grid)), 0.5, 1e-3);
}

TEST(MixtureRender, EllipsesAreDrawnWhereTheKernelsAre) {
    const Target t = makeTarget(Image(64, 64, 1.0f), 64.0);  // 1 mm pixels
    GaussianMixture m;
    m.gaussians.push_back({1.0, Eigen::Vector2d(20.0, 44.0), 16.0 * Eigen::Matrix2d::Identity()});
    const RgbImage img = drawKernelEllipses(m, t, 2, 1.0);
    ASSERT_EQ(img.width, 128);
    auto red = [&](int x, int y) { return img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3]; };
    auto blue = [&](int x, int y) { return img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3 + 2]; };
    // The 1-sigma ring (radius 4 mm = 8 px) about (20, 44) mm = pixel (40, 40).
    EXPECT_GT(red(48, 40), blue(48, 40) + 50);
    EXPECT_GT(red(40, 32), blue(40, 32) + 50);
    EXPECT_EQ(red(60, 60), blue(60, 60));  // grey away from it
}

}  // namespace
}  // namespace caustic
