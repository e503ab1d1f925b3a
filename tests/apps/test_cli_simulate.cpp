// `caustic simulate` end to end: a micropatch from `caustic patch` throws its
// kernel, the files it writes agree with each other, a target gives the
// metrics, and bad input is refused (exit 2, one line on stderr, nothing
// written).

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/lens/target.h"
#include "caustic/core/simulation/metrics.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::runCaustic;
using test::TempDir;

const std::string kCamera = std::string(CAUSTIC_SOURCE_DIR) + "/examples/camera.png";

using test::quoted;

nlohmann::json readJson(const std::filesystem::path& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
}

Eigen::Matrix2d matrix(const nlohmann::json& j) {
    Eigen::Matrix2d m;
    m << j[0][0].get<double>(), j[0][1].get<double>(), j[1][0].get<double>(), j[1][1].get<double>();
    return m;
}

double sumOf(const FloatMap& map) {
    double s = 0.0;
    for (float v : map.values) s += v;
    return s;
}

// docs/optics.md §4's prototype kernel, as `caustic patch` designs it (140 facets,
// 2.8 mm, 250 mm), traced onto a 10 x 8 mm wall in 0.1 mm pixels.
class CliSimulatePatch : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        dir_ = new TempDir;
        const auto r =
            runCaustic("patch --mean-mm 5,-3 --cov-mm2 1.44,0.3,0.36 -q -o " + quoted(*dir_ / "p.pfm"), dir_->path());
        ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    static void TearDownTestSuite() {
        delete dir_;
        dir_ = nullptr;
    }
    // Runs simulate on the patch with `args`, writing into out/NAME.*.
    static test::RunResult simulate(const std::string& name, const std::string& args) {
        return runCaustic("simulate " + quoted(*dir_ / "p.pfm") + " -o " + quoted(*dir_ / "out" / (name + ".png")) +
                              " --metrics " + quoted(*dir_ / "out" / (name + ".json")) +
                              " --wall-mm 0,-7,10,1 --pixel-mm 0.1 --photons 400000 -q " + args,
                          dir_->path());
    }
    static std::filesystem::path out(const std::string& file) { return *dir_ / "out" / file; }

    static TempDir* dir_;
};
TempDir* CliSimulatePatch::dir_ = nullptr;

TEST_F(CliSimulatePatch, ThrowsTheKernelAndItsFilesAgree) {
    const auto r = simulate("c", "");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "");  // -q: nothing to say
    ASSERT_TRUE(std::filesystem::exists(out("c.png")));
    ASSERT_TRUE(std::filesystem::exists(out("c.pfm")));
    ASSERT_TRUE(std::filesystem::exists(out("c.json")));

    const nlohmann::json j = readJson(out("c.json"));
    EXPECT_EQ(j["normals"], "smooth");
    EXPECT_EQ(j["light"]["type"], "collimated");
    EXPECT_EQ(j["irradiance"], out("c.pfm").string());
    EXPECT_EQ(j["wall"]["nx"], 100);
    EXPECT_EQ(j["wall"]["ny"], 80);
    EXPECT_DOUBLE_EQ(j["distance_mm"].get<double>(), 250.0);

    // The landing moments are the kernel's (docs/optics.md §4's level).
    Eigen::Matrix2d cov;
    cov << 1.44, 0.3, 0.3, 0.36;
    const Eigen::Vector2d mean(5.0, -3.0);
    const double sigma = std::sqrt(eigenSymmetric2(cov).lambda_min);
    const Eigen::Vector2d landed(j["landing"]["mean_mm"][0].get<double>(), j["landing"]["mean_mm"][1].get<double>());
    EXPECT_LT((landed - mean).cwiseAbs().maxCoeff(), 0.01 * sigma) << landed.transpose();
    EXPECT_LT((matrix(j["landing"]["cov_mm2"]) - cov).norm() / cov.norm(), 0.03);

    // Every photon is somewhere; the whole caustic is on this wall.
    const nlohmann::json& a = j["accounting"];
    const auto traced = a["traced"].get<std::int64_t>();
    EXPECT_EQ(traced, j["photons"].get<std::int64_t>());
    EXPECT_NEAR(static_cast<double>(traced), 400'000.0, 1'000.0);
    EXPECT_EQ(a["on_image"].get<std::int64_t>() + a["off_image"].get<std::int64_t>() +
                  a["total_internal_reflection"].get<std::int64_t>() + a["lost"].get<std::int64_t>(),
              traced);
    EXPECT_EQ(a["on_image"].get<std::int64_t>(), traced);
    const double on_power = a["on_image_power_mm2"].get<double>();
    EXPECT_NEAR(a["traced_power_mm2"].get<double>(), 2.8 * 2.8, 1e-9);
    EXPECT_NEAR(on_power, 2.8 * 2.8, 1e-9);
    EXPECT_DOUBLE_EQ(j["flux_inside_fraction"].get<double>(), 1.0);

    // The linear irradiance beside the picture holds exactly that power.
    const FloatMap pfm = readPfm(out("c.pfm"));
    EXPECT_EQ(pfm.width, 100);
    EXPECT_EQ(pfm.height, 80);
    EXPECT_NEAR(sumOf(pfm) * 0.1 * 0.1, on_power, 1e-6 * on_power);
    const Image png = loadLuminance(out("c.png"));
    EXPECT_EQ(png.width, 100);
    EXPECT_EQ(png.height, 80);
    EXPECT_GT(maxValue(png), 0.5f);  // white is the caustic's 99.9th percentile
}

TEST_F(CliSimulatePatch, BilinearNormalsSeedsAndDeterminism) {
    ASSERT_EQ(simulate("a", "--seed 5").exit_code, 0);
    ASSERT_EQ(simulate("b", "--seed 5").exit_code, 0);
    ASSERT_EQ(simulate("other", "--seed 6").exit_code, 0);
    const auto r = simulate("bilinear", "--seed 5 --normals bilinear");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(test::readBytes(out("a.pfm")), test::readBytes(out("b.pfm")));
    EXPECT_NE(test::readBytes(out("a.pfm")), test::readBytes(out("other.pfm")));
    EXPECT_NE(test::readBytes(out("a.pfm")), test::readBytes(out("bilinear.pfm")));
    const nlohmann::json j = readJson(out("bilinear.json"));
    EXPECT_EQ(j["normals"], "bilinear");
    EXPECT_EQ(j["seed"], 5);
    // The bilinear surface's lines and dots keep the moments.
    Eigen::Matrix2d cov;
    cov << 1.44, 0.3, 0.3, 0.36;
    EXPECT_LT((matrix(j["landing"]["cov_mm2"]) - cov).norm() / cov.norm(), 0.03);
}

// --wave: the patch's window carried to the wall by wave optics keeps 0.99 of
// the light that reaches the wall in its own spot, at a pitch that carries all
// its slopes; against it as the designed surface, a copy 20 um thicker
// (a constant delay: the same light) keeps the same.
TEST_F(CliSimulatePatch, WaveOpticsKeepsThePatchsLightInItsSpot) {
    const std::string wave = "--wave --window-mm -1.4,-1.4,1.4,1.4 --wavelengths-nm 500,600";
    const auto r = simulate("wave", wave);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = readJson(out("wave.json"));
    EXPECT_EQ(j["mode"], "wave");
    EXPECT_EQ(j["aliased_share"].get<double>(), 0.0);
    EXPECT_LE(j["pitch_um"].get<double>(), j["required_pitch_um"].get<double>());
    const double on_wall = j["on_wall_power_mm2"].get<double>() / j["window_power_mm2"].get<double>();
    EXPECT_GT(on_wall, 0.97);
    EXPECT_NEAR(j["light_kept"].get<double>(), 0.99 * on_wall, 0.003);
    const FloatMap pfm = readPfm(out("wave.pfm"));
    EXPECT_NEAR(sumOf(pfm) * 0.01, j["on_wall_power_mm2"].get<double>(), 1e-3);

    Surface thicker = readSurface(*dir_ / "p.pfm");
    for (float& t : thicker.thickness_mm) t += 0.02f;
    writeSurface(*dir_ / "thicker.pfm", thicker);
    const auto d = simulate("thicker", wave + " --designed " + quoted(*dir_ / "thicker.pfm"));
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const nlohmann::json k = readJson(out("thicker.json"));
    EXPECT_NEAR(k["light_kept"].get<double>(), j["light_kept"].get<double>(), 0.002);
    EXPECT_NEAR(k["designed_light_kept"].get<double>(), j["light_kept"].get<double>(), 0.002);
}

// --source-deg 0.53: the sun widens the kernel by its disc (rho^2 / 4 on each
// variance, rho = 250 tan 0.265 deg), less what the patch's focusing takes
// back through its 3 mm of glass (about 5 % in x, where it magnifies 2.6
// times, 2 % in y: test_light_source.cpp), and keeps its mean; a lamp given by
// size and distance gets its angle.
TEST_F(CliSimulatePatch, SunlightWidensTheKernelByTheSunsDisc) {
    ASSERT_EQ(simulate("collimated", "").exit_code, 0);
    const auto r = simulate("sun", "--source-deg 0.53");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json a = readJson(out("collimated.json")), b = readJson(out("sun.json"));
    const double rho = 250.0 * std::tan(0.265 * M_PI / 180.0);
    const Eigen::Matrix2d grown = matrix(b["landing"]["cov_mm2"]) - matrix(a["landing"]["cov_mm2"]);
    EXPECT_NEAR(grown(0, 0), 0.95 * rho * rho / 4, 0.03 * rho * rho / 4);
    EXPECT_NEAR(grown(1, 1), 0.98 * rho * rho / 4, 0.03 * rho * rho / 4);
    EXPECT_NEAR(b["landing"]["mean_mm"][0].get<double>(), a["landing"]["mean_mm"][0].get<double>(), 0.01);
    EXPECT_NEAR(b["landing"]["mean_mm"][1].get<double>(), a["landing"]["mean_mm"][1].get<double>(), 0.01);
    EXPECT_EQ(b["light"]["source_deg"].get<double>(), 0.53);
    ASSERT_EQ(simulate("lamp", "--source-size-mm 20 --source-distance-mm 2000").exit_code, 0);
    EXPECT_NEAR(readJson(out("lamp.json"))["light"]["source_deg"].get<double>(), 0.573, 0.001);
}

// A flat slab under a target: the light lands uniformly on the footprint,
// which the square picture covers exactly, so all of it is inside; the metrics
// in the JSON are those of the written irradiance against the picture.
TEST(CliSimulate, TargetOnASlabWritesTheMetrics) {
    TempDir dir;
    Surface slab = makeSlab(64, 64, 0.1, 2.0, Eigen::Vector2d(-3.2, -3.2));
    writeSurface(dir / "slab.pfm", slab);
    const auto r =
        runCaustic("simulate " + quoted(dir / "slab.pfm") + " -o " + quoted(dir / "out/c.png") + " --target '" +
                       kCamera + "' --metrics " + quoted(dir / "out/m.json") + " --photons 300000 -q",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = readJson(dir / "out/m.json");
    ASSERT_TRUE(j.contains("metrics"));
    const nlohmann::json& m = j["metrics"];
    ASSERT_TRUE(m["psnr_db"].is_number());
    ASSERT_TRUE(m["ssim"].is_number());
    EXPECT_DOUBLE_EQ(m["flux_inside_fraction"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(j["flux_inside_fraction"].get<double>(), 1.0);
    EXPECT_EQ(j["wall"]["nx"], 512);
    EXPECT_EQ(j["wall"]["ny"], 512);
    EXPECT_DOUBLE_EQ(j["target"]["width_mm"].get<double>(), 6.4);
    EXPECT_NEAR(j["wall"]["origin_mm"][0].get<double>(), -3.2, 1e-12);
    EXPECT_NEAR(j["wall"]["origin_mm"][1].get<double>(), -3.2, 1e-12);

    // The same numbers from the files: the picture against the irradiance.
    const Image irradiance = toImage(readPfm(dir / "out/c.pfm"));
    const ImageComparison again = compareToTarget(loadLuminance(kCamera), irradiance);
    EXPECT_DOUBLE_EQ(m["psnr_db"].get<double>(), again.psnr_db);
    EXPECT_DOUBLE_EQ(m["ssim"].get<double>(), again.ssim);
    // A uniform glow is a poor picture of a camera man, but not nothing.
    EXPECT_GT(again.psnr_db, 0.0);
    EXPECT_LT(again.ssim, 0.5);
    EXPECT_GT(again.ssim, -1.0);
    // The slab's irradiance is 1 on average (about 0.6 photons a pixel here).
    EXPECT_NEAR(sum(irradiance) / (512.0 * 512.0), 1.0, 1e-5);
    const Image png = loadLuminance(dir / "out/c.png");
    EXPECT_EQ(png.width, 512);
    EXPECT_EQ(png.height, 512);
}

// Bad input: exit status 2, exactly one line on stderr naming the problem,
// and nothing written (the outputs' directory is not even created; the inputs'
// directory holds what it held).
class CliSimulateBadInput : public ::testing::Test {
  protected:
    void SetUp() override {
        writeSurface(dir / "slab.pfm", makeSlab(16, 12, 0.25, 2.0));
        before = dir.files();
    }
    void expectRefused(const std::string& surface, const std::string& args, const std::string& fragment) {
        const auto r = runCaustic("simulate " + quoted(dir / surface) + " -o " + quoted(dir / "out/c.png") +
                                      " --metrics " + quoted(dir / "out/m.json") + " --photons 1000 " + args,
                                  dir.path());
        EXPECT_EQ(r.exit_code, 2) << surface << " " << args << "\n" << r.err;
        EXPECT_EQ(test::countLines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "out")) << "something was written for " << surface << " " << args;
        EXPECT_EQ(dir.files(), before) << surface << " " << args;
    }
    // The slab's PFM replaced by `values` (nx x ny), the sidecar kept.
    void replacePfm(int nx, int ny, const std::vector<float>& values) { writePfm(dir / "slab.pfm", {nx, ny, values}); }

    TempDir dir;
    std::vector<std::string> before;
};

TEST_F(CliSimulateBadInput, TheSurface) {
    std::vector<float> values(16 * 12, 2.0f);
    values[37] = std::numeric_limits<float>::quiet_NaN();
    replacePfm(16, 12, values);
    expectRefused("slab.pfm", "", "not finite at sample (5, 2)");
    values[37] = -0.5f;
    replacePfm(16, 12, values);
    expectRefused("slab.pfm", "", "negative thickness -0.5");
    replacePfm(16, 10, std::vector<float>(16 * 10, 2.0f));  // the sidecar says 16 x 12
    expectRefused("slab.pfm", "", "sidecar says");
    replacePfm(16, 12, std::vector<float>(16 * 12, 2.0f));
    std::filesystem::remove(dir / "slab.json");
    before = dir.files();
    expectRefused("slab.pfm", "", "slab.json");
    expectRefused("missing.pfm", "", "missing");
}

TEST_F(CliSimulateBadInput, TheOptions) {
    expectRefused("slab.pfm", "--distance-mm 0", "--distance-mm");
    expectRefused("slab.pfm", "--distance-mm -5", "--distance-mm");
    expectRefused("slab.pfm", "--distance-mm 1.5", "thickness");  // the wall inside the glass
    expectRefused("slab.pfm", "--photons 0", "photons");
    expectRefused("slab.pfm", "--light-mm 0,0,-1", "above the flat face");
    expectRefused("slab.pfm", "--light-mm 0,0", "light-mm");
    expectRefused("slab.pfm", "--wall-mm 1,0,0,1", "--wall-mm");
    expectRefused("slab.pfm", "--wall-mm 0,0,1", "wall-mm");
    expectRefused("slab.pfm", "--wall-mm 0,0,1,1 --pixel-mm 0", "--pixel-mm");
    expectRefused("slab.pfm", "--target " + quoted(dir / "missing.png"), "missing.png");
    expectRefused("slab.pfm", "--normals cubic", "--normals");
    expectRefused("slab.pfm", "--source-deg 40", "30 degrees");
    expectRefused("slab.pfm", "--source-size-mm 5", "source-distance-mm");
    expectRefused("slab.pfm", "--wave", "window-mm");
    expectRefused("slab.pfm", "--wave --window-mm 0,0,9,9", "footprint");
    expectRefused("slab.pfm", "--wave --window-mm 0,0,1,1 --wave-pitch-um -1", "--wave-pitch-um");
    expectRefused("slab.pfm", "--wave --window-mm 0,0,1,1 --light-mm 0,0,100", "collimated");
    expectRefused("slab.pfm", "--wave --window-mm 0,0,1,1 --designed " + quoted(dir / "missing.pfm"), "missing");
}

TEST_F(CliSimulateBadInput, TheOutputs) {
    const auto r = runCaustic("simulate " + quoted(dir / "slab.pfm") + " -o " + quoted(dir / "out/c.jpg"), dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("PNG"), std::string::npos) << r.err;
    // Over the input's own files.
    const auto over =
        runCaustic("simulate " + quoted(dir / "slab.pfm") + " -o " + quoted(dir / "slab.png"), dir.path());
    EXPECT_EQ(over.exit_code, 2);
    EXPECT_EQ(test::countLines(over.err), 1) << over.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "out"));
    EXPECT_EQ(dir.files(), before);
}

}  // namespace
}  // namespace caustic
