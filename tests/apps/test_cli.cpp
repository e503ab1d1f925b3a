// The `caustic` command: the decomposition end to end, job files, and bad
// input (one line on stderr, a non-zero exit, nothing written).

#include <gtest/gtest.h>

#include <fstream>

#include "caustic/core/io/mixture_io.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/job_config.h"
#include "caustic/pipeline/config/material_config.h"
#include "cli/parse.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::runCaustic;
using test::TempDir;

const std::string kCamera = std::string(CAUSTIC_SOURCE_DIR) + "/examples/camera.png";
const std::string kSmall = " --gaussians 64 --samples 60000 --iterations 4";

TEST(CliDecompose, WritesTheMixtureAndItsPictures) {
    TempDir dir;
    const auto r =
        runCaustic("decompose '" + kCamera + "' -o '" + (dir / "mix.json").string() + "'" + kSmall, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"mix-ellipses.png", "mix-render.png", "mix.json"}));
    const GaussianMixture m = readMixture(dir / "mix.json");
    EXPECT_EQ(m.gaussians.size(), 64u);
    EXPECT_DOUBLE_EQ(m.width_mm, 89.6);
    for (const Gaussian& g : m.gaussians) EXPECT_DOUBLE_EQ(g.weight, 1.0 / 64);
    std::ifstream in(dir / "mix.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["log_likelihood"].size(), 5u);
    EXPECT_GT(j["metrics"]["ssim"].get<double>(), 0.2);
    EXPECT_GT(j["metrics"]["psnr_db"].get<double>(), 10.0);
    EXPECT_GT(j["metrics"]["flux_inside_fraction"].get<double>(), 0.9);
    EXPECT_TRUE(j["timing_s"].contains("em"));
}

TEST(CliDecompose, SameSeedSameFileDifferentSeedDifferentMixture) {
    TempDir dir;
    auto run = [&](const std::string& name, int seed) {
        const auto r = runCaustic("decompose '" + kCamera + "' -o '" + (dir / name).string() + "'" + kSmall +
                                      " --seed " + std::to_string(seed),
                                  dir.path());
        EXPECT_EQ(r.exit_code, 0) << r.err;
        std::ifstream in(dir / name);
        return nlohmann::json::parse(in)["gaussians"];
    };
    EXPECT_EQ(run("a.json", 5), run("b.json", 5));
    EXPECT_NE(run("a.json", 5), run("c.json", 6));
}

TEST(JobConfig, DefaultJobFileEqualsTheBuiltInDefaults) {
    DecomposeOptions o;
    o.gaussians = 7;  // every value must come from the file
    o.samples = 9;
    o.iterations = 1;
    o.seed = 99;
    o.width_mm = 1.0;
    o.cutoff = 2.0;
    o.isotropic = true;
    o.eigenvalue_floor_px2 = 1.0;
    o.ccvt_points_per_site = 3;
    o.ccvt_max_points = 100;
    o.ccvt_max_iterations = 2;
    o.ccvt_neighbours = 1;
    pipeline::applyJobFile(std::string(CAUSTIC_SOURCE_DIR) + "/configs/jobs/default.toml", o);
    const DecomposeOptions d;
    EXPECT_EQ(o.gaussians, d.gaussians);
    EXPECT_EQ(o.samples, d.samples);
    EXPECT_EQ(o.iterations, d.iterations);
    EXPECT_EQ(o.seed, d.seed);
    EXPECT_EQ(o.width_mm, d.width_mm);
    EXPECT_EQ(o.cutoff, d.cutoff);
    EXPECT_EQ(o.isotropic, d.isotropic);
    EXPECT_EQ(o.eigenvalue_floor_px2, d.eigenvalue_floor_px2);
    EXPECT_EQ(o.ccvt_points_per_site, d.ccvt_points_per_site);
    EXPECT_EQ(o.ccvt_max_points, d.ccvt_max_points);
    EXPECT_EQ(o.ccvt_max_iterations, d.ccvt_max_iterations);
    EXPECT_EQ(o.ccvt_neighbours, d.ccvt_neighbours);
}

TEST(JobConfig, RefusesTyposWrongTypesAndBadValues) {
    TempDir dir;
    auto expectBad = [&](const std::string& text, const std::string& fragment) {
        test::writeBytes(dir / "job.toml", text);
        DecomposeOptions o;
        try {
            pipeline::applyJobFile(dir / "job.toml", o);
            FAIL() << "accepted: " << text;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("job.toml"), std::string::npos) << e.what();
        }
    };
    expectBad("[decompose]\ngausians = 10\n", "unknown key decompose.gausians");
    expectBad("[decompose]\ngaussians = \"many\"\n", "integer");
    expectBad("[decompose]\ngaussians = 0\n", "at least 1");
    expectBad("[decompose]\nisotropic = 1\n", "true or false");
    expectBad("[target]\nwidth_mm = -3\n", "positive");
    expectBad("[decompse]\n", "unknown table");
    expectBad("[decompose\n", "job.toml:");
}

// Runs decompose with `args` in a fresh directory and checks the bad-input
// contract: exit status 2, exactly one line on stderr, and no file written.
void expectRefused(const std::string& args, const std::string& fragment) {
    TempDir dir;
    const auto r = runCaustic("decompose " + args + " -o '" + (dir / "out/mix.json").string() + "'", dir.path());
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "out")) << "something was written for " << args;
}

TEST(CliBadInput, OneLineNonZeroExitNothingWritten) {
    TempDir inputs;
    test::writeBytes(inputs / "text.png", "hello, not an image\n");
    std::string rows(32 * 32, '\x40');
    const std::string png = test::makePng(32, 32, 8, 0, rows);
    test::writeBytes(inputs / "cut.png", png.substr(0, png.size() - 30));
    test::writeBytes(inputs / "zero.png", test::pngHeaderOnly(0, 16) + test::pngChunk("IEND", ""));
    test::writeBytes(inputs / "black.png", test::makePng(32, 32, 8, 0, std::string(32 * 32, '\0')));
    test::writeBytes(inputs / "huge.png", test::pngHeaderOnly(100000, 100000) + test::pngChunk("IEND", ""));
    test::writeBytes(inputs / "ok.png", png);
    auto q = [&](const std::string& name) {
        std::string quoted = "'";  // built in steps: GCC 12 warns falsely (-Wrestrict) on the one-liner
        quoted += (inputs / name).string();
        quoted += "'";
        return quoted;
    };

    expectRefused(q("missing.png"), "no such file");
    expectRefused(q("text.png"), "not a PNG or JPEG");
    expectRefused(q("cut.png"), "truncated");
    expectRefused(q("zero.png"), "zero size");
    expectRefused(q("black.png"), "all black");
    expectRefused(q("huge.png"), "limit");
    expectRefused(q("ok.png") + " --gaussians 0", "at least 1");
    expectRefused(q("ok.png") + " --gaussians -4", "at least 1");
    expectRefused(q("ok.png") + " --gaussians 500 --samples 100", "more Gaussians");
    expectRefused(q("ok.png") + " --gaussians lots", "gaussians");
    expectRefused(q("ok.png") + " --width-mm 0", "width");
    expectRefused(q("ok.png") + " --job " + q("missing.toml"), "missing.toml");
    expectRefused(q("ok.png") + " --no-such-flag", "no-such-flag");
}

TEST(CliBadInput, MissingArgumentsAndUnknownCommand) {
    TempDir dir;
    for (const std::string args : {"", "decompose", "frobnicate x"}) {
        const auto r = runCaustic(args, dir.path());
        EXPECT_EQ(r.exit_code, 2) << args;
        EXPECT_EQ(test::countLines(r.err), 1) << args << ": " << r.err;
    }
    EXPECT_TRUE(dir.files().empty());
}

TEST(MaterialConfig, PmmaFileEqualsTheBuiltInDefault) {
    EXPECT_EQ(pipeline::readMaterial(std::string(CAUSTIC_SOURCE_DIR) + "/configs/materials/pmma.toml").ior,
              pipeline::Material{}.ior);
    TempDir dir;
    test::writeBytes(dir / "m.toml", "[material]\nior = 0.9\n");
    EXPECT_THROW(pipeline::readMaterial(dir / "m.toml"), InputError);
    test::writeBytes(dir / "m.toml", "[material]\nior = 1.5\ncolour = 3\n");
    EXPECT_THROW(pipeline::readMaterial(dir / "m.toml"), InputError);
}

TEST(Parse, CommaSeparatedNumbers) {
    EXPECT_EQ(cli::parseNumbers("1.5,-2", 2, "--x"), (std::vector<double>{1.5, -2.0}));
    EXPECT_EQ(cli::parseNumbers(" 1, 2 ,3", 3, "--x"), (std::vector<double>{1.0, 2.0, 3.0}));
    for (const char* bad : {"1", "1,2,3", "1,,2", "a,b", "1,2,", "1,nan", "1,2x"})
        EXPECT_THROW(cli::parseNumbers(bad, 2, "--x"), InputError) << bad;
}

TEST(CliPatch, WritesASurfaceThatReadsBack) {
    TempDir dir;
    const auto r = runCaustic(
        "patch --mean-mm 5,-3 --cov-mm2 1.44,0.3,0.36 --facets 60 -o '" + (dir / "p.pfm").string() + "'", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"p.json", "p.pfm", "p.png"}));
    const Surface s = readSurface(dir / "p.pfm");
    EXPECT_EQ(s.nx, 60);
    EXPECT_NEAR(s.widthMm(), 2.8, 1e-12);
    EXPECT_NEAR(s.origin_mm.x(), -1.4, 1e-12);
    EXPECT_EQ(s.ior, 1.49);
}

TEST(CliPatch, BadInput) {
    auto refused = [](const std::string& args, const std::string& fragment) {
        TempDir dir;
        const auto r = runCaustic("patch " + args + " -o '" + (dir / "out/p.pfm").string() + "'", dir.path());
        EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
        EXPECT_EQ(test::countLines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "out"));
    };
    refused("--mean-mm 0,0 --cov-mm2 1,2,1", "positive definite");
    refused("--mean-mm 0,0 --cov-mm2 1,0", "--cov-mm2");
    refused("--mean-mm 0 --cov-mm2 1,0,1", "--mean-mm");
    refused("--mean-mm 0,0 --cov-mm2 1,0,1 --distance-mm 0", "distance");
    refused("--mean-mm 0,0 --cov-mm2 1,0,1 --distance-mm -5", "distance");
    refused("--mean-mm 0,0 --cov-mm2 1,0,1 --light-mm 0,0,-100", "above");
    refused("--mean-mm 900,0 --cov-mm2 1,0,1", "cannot be reached");
}

}  // namespace
}  // namespace caustic
