// `caustic run`: the whole flow on the small job (design, plan, post, estimate,
// dry-run, as milled, focus strip, report), and bad input (one line on stderr,
// exit 2, nothing written).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "caustic/core/io/file_manifest.h"
#include "caustic/core/lens/surface.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/run.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::readBytes;
using test::runCaustic;
using test::TempDir;
using test::writeBytes;

const std::string kSource = CAUSTIC_SOURCE_DIR;

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
    double ma = 0, mb = 0;
    for (std::size_t k = 0; k < a.size(); ++k) ma += a[k] / a.size(), mb += b[k] / b.size();
    double ab = 0, aa = 0, bb = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
        ab += (a[k] - ma) * (b[k] - mb);
        aa += (a[k] - ma) * (a[k] - ma);
        bb += (b[k] - mb) * (b[k] - mb);
    }
    return ab / std::sqrt(aa * bb);
}

TEST(CliRun, StandardStockThicknesses) {
    EXPECT_EQ(pipeline::standardStockThicknessMm(3.0), 10.0);
    EXPECT_EQ(pipeline::standardStockThicknessMm(10.0), 10.0);
    EXPECT_EQ(pipeline::standardStockThicknessMm(10.01), 12.0);
    EXPECT_EQ(pipeline::standardStockThicknessMm(17.64), 20.0);
    EXPECT_THROW(pipeline::standardStockThicknessMm(41.0), InputError);
}

TEST(CliRun, SmallJobWritesTheWholeFlowAndItsReport) {
    TempDir dir;
    const auto out = dir / "out";
    // An earlier run's directory (recognised: its run.json lists what it holds) is replaced whole.
    std::filesystem::create_directories(out);
    writeBytes(out / "stale.txt", "from before\n");
    writeBytes(out / "run.json", nlohmann::json{{"files", toJson(manifestOf(out))}}.dump() + "\n");
    const auto r = runCaustic("run " + q(kSource + "/examples/letter-f.png") + " -o " + q(out) + " --job " +
                                  q(kSource + "/configs/jobs/small.toml") + " -q",
                              dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "");                                       // --quiet: nothing but errors
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"out"}));  // no staging directory left behind
    EXPECT_FALSE(std::filesystem::exists(out / "stale.txt"));
    for (const char* f : {"index.html",
                          "run.json",
                          "job.rml",
                          "job.rml.json",
                          "job.nc",
                          "job.nc.json",
                          "estimate-rml.json",
                          "estimate-gcode.json",
                          "milled.pfm",
                          "milled.json",
                          "milled-surface.pfm",
                          "milled-surface.json",
                          "design/surface.pfm",
                          "design/metrics.json",
                          "design/anneal.json",
                          "design/mixture.json",
                          "design/caustic.png",
                          "plan/plan.json",
                          "plan/fine.ctp",
                          "plan/draft.png",
                          "report/em.svg",
                          "report/anneal.svg",
                          "report/heightmap-scale.svg",
                          "report/relief.png",
                          "report/heightmap.png",
                          "report/milled-caustic.png",
                          "report/source-caustic.png",
                          "report/source-milled-caustic.png"})
        EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
    for (const char* f : {"0.8", "0.9", "1.0", "1.1", "1.2"})
        EXPECT_TRUE(std::filesystem::exists(out / ("report/focus-" + std::string(f) + ".png"))) << f;

    // Every picture the page shows is there, by a relative path, and nothing comes from elsewhere.
    const std::string html = readBytes(out / "index.html");
    const std::regex src("src=\"([^\"]+)\"");
    int pictures = 0;
    for (auto it = std::sregex_iterator(html.begin(), html.end(), src); it != std::sregex_iterator(); ++it) {
        const std::string s = (*it)[1];
        EXPECT_EQ(s.find(':'), std::string::npos) << s;
        EXPECT_NE(s.front(), '/') << s;
        EXPECT_TRUE(std::filesystem::exists(out / s)) << s;
        ++pictures;
    }
    EXPECT_GE(pictures, 20);
    for (const char* needle : {"log-likelihood per iteration", "energy per sweep", "Figure 13", "link-rate check",
                               "Checks", "inside the envelope", "deep enough to mill", "lens fits the stock",
                               "As milled, in sunlight (0.53\u00b0): SSIM"})
        EXPECT_NE(html.find(needle), std::string::npos) << needle;

    std::ifstream in(out / "run.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    // run.json lists every file of the run, as a later run recognises it.
    EXPECT_EQ(manifestDifference(out, manifestFromJson(j.at("files"), "run.json"), "the run", {"run.json"}), "");
    EXPECT_GT(j.at("files").size(), 10u);
    ASSERT_EQ(j["focus"].size(), 5u);
    EXPECT_DOUBLE_EQ(j["focus"][2]["distance_mm"].get<double>(), 250.0);
    // In focus the caustic is closest to the target.
    for (int k : {0, 4}) EXPECT_LT(j["focus"][k]["ssim"].get<double>(), j["focus"][2]["ssim"].get<double>());
    // The lattice fine pass's band, measured on both programs read back, is the planner's (plan.json).
    const nlohmann::json plan = nlohmann::json::parse(readBytes(out / "plan" / "plan.json"));
    const nlohmann::json& planned = plan["passes"].back()["lattice"]["band_measured"];
    for (const char* lang : {"rml", "gcode"}) {
        const nlohmann::json& b = j["fine_band_as_posted"][lang];
        EXPECT_LE(b["max_below_um"].get<double>(), 1.0 + 1e-6) << lang;
        EXPECT_NEAR(b["max_below_um"].get<double>(), planned["max_below_um"].get<double>(), 1e-6) << lang;
        EXPECT_NEAR(b["max_above_um"].get<double>(), planned["max_above_um"].get<double>(), 1e-6) << lang;
        EXPECT_NEAR(b["line_mm"].get<double>(), planned["line_mm"].get<double>(), 1e-6) << lang;
        // and the program's sidecar carries it in its fine pass
        const nlohmann::json side = nlohmann::json::parse(
            readBytes(out / (std::string("job.") + (lang == std::string("rml") ? "rml" : "nc") + ".json")));
        const nlohmann::json& fine = side["passes"][1];
        EXPECT_EQ(fine["name"], "fine") << lang;
        EXPECT_DOUBLE_EQ(fine["band"]["max_below_um"].get<double>(), b["max_below_um"].get<double>()) << lang;
        EXPECT_DOUBLE_EQ(fine["band"]["outside_band_mm"].get<double>(), b["outside_band_mm"].get<double>()) << lang;
    }
    std::vector<std::string> steps;
    for (const auto& s : j["steps"]) steps.push_back(s["step"]);
    EXPECT_EQ(steps, (std::vector<std::string>{"design", "plan", "post", "estimate", "dry-run", "simulate as milled",
                                               "wave optics", "simulate under the source", "focus strip", "report"}));
    // The wave check of small.toml's one patch: the designed surface keeps its 99 % spot's
    // light (less what diffracts past the wall), the as-milled face less, both shares.
    const nlohmann::json& wave = j["wave_check"];
    ASSERT_EQ(wave["patches"].size(), 1u);
    const nlohmann::json& wp = wave["patches"][0];
    EXPECT_GT(wp["designed_kept"].get<double>(), 0.9);
    EXPECT_LE(wp["milled_kept"].get<double>(), wp["designed_kept"].get<double>() + 0.02);
    EXPECT_GT(wp["milled_kept"].get<double>(), 0.0);
    EXPECT_DOUBLE_EQ(wave["mechanical_step_z_mm"].get<double>(), 0.0025);
    const double continuous = wp["continuous_z_kept"].get<double>();
    EXPECT_GT(continuous, 0.0);
    EXPECT_LE(continuous, wp["designed_kept"].get<double>() + 0.02);
    const std::string cell = std::to_string(wp["cell"].get<int>());
    for (const char* which : {"designed", "milled", "alternative"})
        EXPECT_TRUE(std::filesystem::exists(out / "report" / ("wave-" + cell + "-" + which + ".png"))) << which;
    EXPECT_NE(html.find("Wave optics, patch by patch"), std::string::npos);
    std::printf("wave check, patch %s: designed keeps %.3f, as milled %.3f (continuous Z %.3f) (%.1f s)\n",
                cell.c_str(), wp["designed_kept"].get<double>(), wp["milled_kept"].get<double>(), continuous,
                wave["seconds"].get<double>());
    EXPECT_EQ(j["metrics"]["under_source"]["label"], "in sunlight (0.53\u00b0)");
    EXPECT_GT(j["metrics"]["under_source"]["milled_vs_target"]["ssim"].get<double>(), 0.0);
    EXPECT_GT(j["estimate_s"]["rml"].get<double>(), 0.0);
    EXPECT_GT(j["estimate_s"]["dry_run_simulated"].get<double>(), 0.0);
    std::ifstream er(out / "estimate-rml.json");
    const nlohmann::json e = nlohmann::json::parse(er);
    ASSERT_EQ(e["passes"].size(), 3u);  // draft, fine, and the moves outside the passes
    EXPECT_EQ(e["passes"][0]["name"], "draft");
    EXPECT_EQ(e["passes"][1]["name"], "fine");

    // The as-milled face, in the optics frame: the designed lens, not its mirror image, swept
    // exactly on the 0.01 mm lattice (a node on each footprint edge, so one pitch wider).
    const Surface design = readSurface(out / "design/surface.pfm");
    const Surface milled = readSurface(out / "milled-surface.pfm");
    EXPECT_NEAR(milled.pixel_mm, 0.01, 1e-12);
    EXPECT_NEAR(milled.widthMm(), design.widthMm() + 0.01, 1e-9);
    EXPECT_TRUE(j["as_milled_face"]["swept"].get<bool>());
    EXPECT_DOUBLE_EQ(j["as_milled_face"]["mechanical_step_z_mm"].get<double>(), 0.0);  // rays: a continuous Z
    EXPECT_EQ(j["as_milled_face"]["nodes"][0].get<int>(), milled.nx);
    std::vector<double> m, same, flipped;
    double mean_residual = 0.0, deepest_at_samples = 0.0;
    int samples = 0, deeper = 0;
    for (int jj = 0; jj < milled.ny; ++jj)
        for (int i = 0; i < milled.nx; ++i) {
            const Eigen::Vector2d p = milled.sampleMm(i, jj);
            const double t = sampleSurface(design, p.x(), p.y()).t_mm;
            const Eigen::Vector2d mirror(p.x(),
                                         design.origin_mm.y() + design.heightMm() - (p.y() - design.origin_mm.y()));
            m.push_back(milled.at(i, jj));
            same.push_back(t);
            flipped.push_back(sampleSurface(design, mirror.x(), mirror.y()).t_mm);
            mean_residual += (milled.at(i, jj) - t) / (static_cast<double>(milled.nx) * milled.ny);
            // Every other node is a design sample (the compensation is exact there; between
            // samples the design's interpolation across a patch border's step is not the part).
            if (i % 2 == 1 && jj % 2 == 1) {
                deepest_at_samples = std::max(deepest_at_samples, t - milled.at(i, jj));
                ++samples;
                deeper += t - milled.at(i, jj) > 0.0022;
            }
        }
    const double c_same = correlation(m, same), c_flipped = correlation(m, flipped);
    std::printf(
        "as milled: correlation %.3f with the design, %.3f with its mirror image; deepest below a design sample "
        "%.2f um, %d of %d samples deeper than 2.2 um; mean residual %.4f mm\n",
        c_same, c_flipped, deepest_at_samples * 1e3, deeper, samples, mean_residual);
    EXPECT_GT(c_same, 0.9);
    EXPECT_GT(c_same, c_flipped + 0.2);
    // No gouge: below a design sample by no more than the exact sweep's 2.1 um of the lattice
    // pass inside the part (its band's micron below the path, and the tip's edge between the
    // points where the path is known), and 3.8 um at the rim (tests/postproc/test_lattice_pass.cpp).
    EXPECT_LT(deeper, samples / 10000);
    EXPECT_LT(deepest_at_samples, 0.001 + 0.004);
    EXPECT_GE(mean_residual, 0.0);
    EXPECT_LT(mean_residual, 0.05);
}

TEST(CliRun, BadInputIsOneLineExitTwoNothingWritten) {
    TempDir dir;
    const std::string image = q(kSource + "/examples/letter-f.png");
    const std::string small = kSource + "/configs/jobs/small.toml";
    // Each of these fails before any work: a job of that table alone is enough.
    auto job = [&](const std::string& name, const std::string& text) {
        writeBytes(dir / name, text);
        return q(dir / name);
    };
    writeBytes(dir / "file.txt", "not a directory\n");
    std::filesystem::create_directories(dir / "busy");
    writeBytes(dir / "busy" / "keep.txt", "someone's\n");
    const std::vector<std::pair<std::string, std::string>> cases = {
        {q(dir / "missing.png") + " --job " + q(small), "missing.png"},
        {image + " --job " + job("typo.toml", "[mil]\nx = 1\n"), "unknown table [mil]"},
        {image + " --job " + job("key.toml", "[dry_run]\npixels = 1\n"), "unknown key dry_run.pixels"},
        {image + " --job " + job("axis.toml", "[mill]\naxis = \"z\"\n"), "mill.axis"},
        {image + " --job " + job("step.toml", "[mill]\nfine_stepover_mm = -1\n"), "mill.fine_stepover_mm"},
        {image + " --job " + job("pixel.toml", "[dry_run]\npixel_mm = 0.015\n"), "dry_run.pixel_mm"},
        {image + " --job " + job("face.toml", "[dry_run]\nface_pixel_mm = 0\n"), "dry_run.face_pixel_mm"},
        {image + " --job " + job("wave.toml", "[simulate]\nwave_patches = -1\n"), "simulate.wave_patches"},
        {image + " --job " + job("nm.toml", "[simulate]\nwave_wavelengths_nm = [550, \"red\"]\n"),
         "simulate.wave_wavelengths_nm"},
        {image + " --job " + job("stock.toml", "[mill]\nstock = \"nowhere.toml\"\n"), "nowhere.toml"},
    };
    for (const auto& [args, expected] : cases) {
        const auto r = runCaustic("run " + args + " -o " + q(dir / "out"), dir.path());
        EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("caustic: error: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(expected), std::string::npos) << args << "\n" << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "out")) << args;
    }
    for (const auto& [out, expected] : std::vector<std::pair<std::string, std::string>>{
             {"file.txt", "not a directory"}, {"busy", "not an earlier run"}}) {
        const auto r = runCaustic("run " + image + " --job " + q(small) + " -o " + q(dir / out), dir.path());
        EXPECT_EQ(r.exit_code, 2) << r.err;
        EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    }
    EXPECT_EQ(readBytes(dir / "busy" / "keep.txt"), "someone's\n");
    // Nothing else appeared: no output, no staging directory.
    std::vector<std::string> files = dir.files();
    files.erase(std::remove_if(files.begin(), files.end(), [](const std::string& f) { return f.ends_with(".toml"); }),
                files.end());
    EXPECT_EQ(files, (std::vector<std::string>{"busy", "file.txt"}));
}

}  // namespace
}  // namespace caustic
