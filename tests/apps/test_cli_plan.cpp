// `caustic plan`: the plan directory, a two-tool plan posted, estimated and dry-run as
// a job, and bad input (one line on stderr, exit 2, nothing written).

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "apps/cli_test_surfaces.h"
#include "caustic/core/lens/surface.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/toolpath_io.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::runCaustic;
using test::TempDir;
using test::writeBytes;

const std::string kConfigs = std::string(CAUSTIC_SOURCE_DIR) + "/configs";

using test::dimple;

// The lattice fine pass may lie a micron below the compensated path (its band); no other pass below at all.
constexpr double kFineBandBelowMm = 0.001;

TEST(CliPlan, WritesBothPassesThePlanAndThePreviews) {
    TempDir dir;
    writeSurface(dir / "s.pfm", dimple());
    const auto r = runCaustic("plan '" + (dir / "s.pfm").string() + "' -o '" + (dir / "plan").string() + "' --stock " +
                                  kConfigs + "/stock/pmma-50x50x8.toml --tool " + kConfigs +
                                  "/tools/c2-171-010k.toml --machine " + kConfigs + "/machines/egx-600.toml --axis y",
                              dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(dir / "plan"))
        files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    EXPECT_EQ(files, (std::vector<std::string>{"draft.ctp", "draft.png", "fine.ctp", "fine.png", "plan.json"}));
    std::ifstream in(dir / "plan" / "plan.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_EQ(j["passes"].size(), 2u);
    EXPECT_EQ(j["passes"][0]["name"], "draft");
    EXPECT_EQ(j["passes"][0]["layers"].size(), 3u);  // 8 mm stock, 2 mm thinnest, + 0.2 leave: 5.8 mm in 3 layers
    EXPECT_EQ(j["passes"][1]["stepover_mm"].get<double>(), 0.02);
    for (const auto& p : j["passes"]) {
        EXPECT_EQ(p["axis"], "y");
        EXPECT_LE(p["gouge"]["max_mm"].get<double>(), kFineBandBelowMm + 1e-9);
        EXPECT_GT(p["time_s"].get<double>(), 0.0);
        EXPECT_GT(p["link_bytes_s"].get<double>(), 0.0);
        EXPECT_GT(p["cut_mm"].get<double>(), 0.0);
    }
    EXPECT_NEAR(j["total"]["time_s"].get<double>(),
                j["passes"][0]["time_s"].get<double>() + j["passes"][1]["time_s"].get<double>(), 1e-6);
    const planner::Toolpath t = pipeline::readPlanToolpath(dir / "plan");
    ASSERT_EQ(t.passes.size(), 2u);
    EXPECT_EQ(t.passes[0].name, "draft");
    EXPECT_EQ(t.passes[1].name, "fine");
    EXPECT_EQ(t.machine, "Roland EGX-600");
    EXPECT_EQ(t.passes[1].moves.size(), j["passes"][1]["moves"].get<std::size_t>());
}

TEST(CliPlan, ARoughingToolRoughsThenTheCutterRestsAndFinishesAndPostsAJob) {
    TempDir dir;
    writeSurface(dir / "s.pfm", dimple());
    const auto r =
        runCaustic("plan '" + (dir / "s.pfm").string() + "' -o '" + (dir / "plan").string() + "' --stock " + kConfigs +
                       "/stock/pmma-50x50x8.toml --rough-tool " + kConfigs + "/tools/flat-3.175mm.toml",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(dir / "plan" / "plan.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["toolpaths"], (nlohmann::json{"rough.ctp", "rest.ctp", "fine.ctp"}));
    EXPECT_EQ(j["rough_tool"]["name"], "flat end mill 3.175 mm");
    EXPECT_EQ(j["passes"][0]["tool"], "flat end mill 3.175 mm");
    EXPECT_FALSE(j["passes"][1].contains("tool"));  // the plan's own cutter
    for (const auto& p : j["passes"])
        EXPECT_LE(p["gouge"]["max_mm"].get<double>(), kFineBandBelowMm + 1e-9) << p["name"];
    EXPECT_EQ(j["passes"][0]["leave_mm"].get<double>(), 0.2);
    ASSERT_TRUE(j.contains("touch_off_mm"));
    EXPECT_EQ(j["touch_off_mm"][2].get<double>(), 0.0);
    const planner::Toolpath t = pipeline::readPlanToolpath(dir / "plan");
    ASSERT_EQ(t.passes.size(), 3u);
    EXPECT_EQ(planner::toolRuns(t).size(), 2u);
    const auto post =
        runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / "job.rml").string() + "'", dir.path());
    ASSERT_EQ(post.exit_code, 0) << post.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "job.rml"));
    EXPECT_TRUE(std::filesystem::exists(dir / "job.1.rml"));
    EXPECT_TRUE(std::filesystem::exists(dir / "job.2.rml"));
    const nlohmann::json job = nlohmann::json::parse(test::readBytes(dir / "job.job.json"));
    EXPECT_EQ(job["programs"][0]["passes"], (nlohmann::json{"rough"}));
    EXPECT_EQ(job["programs"][1]["passes"], (nlohmann::json{"rest", "fine"}));
    EXPECT_EQ(job["touch_off_mm"], j["touch_off_mm"]);
}

// The two-tool job the whole way: estimate it (each program, the change as the
// operator's step, the sum), dry-run it with each program's tool; its as-milled
// face against the single-tool job's, where both cut the same fine pass.
TEST(CliTwoToolJob, DryRunsToTheSingleToolFaceWithinAStepAndEstimatesEachProgram) {
    TempDir dir;
    writeSurface(dir / "s.pfm", dimple());
    const std::string plan = "plan '" + (dir / "s.pfm").string() + "' --stock " + kConfigs + "/stock/pmma-50x50x8.toml";
    const std::string flat = kConfigs + "/tools/flat-3.175mm.toml";
    auto r = runCaustic(plan + " -o '" + (dir / "p1").string() + "'", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = runCaustic(plan + " -o '" + (dir / "p2").string() + "' --rough-tool " + flat, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // Both cut the same fine pass.
    EXPECT_EQ(planner::readToolpath(dir / "p1" / "fine.ctp").passes.at(0).moves,
              planner::readToolpath(dir / "p2" / "fine.ctp").passes.at(0).moves);
    r = runCaustic("-q post '" + (dir / "p1").string() + "' -o '" + (dir / "one.rml").string() + "'", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = runCaustic("-q post '" + (dir / "p2").string() + "' -o '" + (dir / "two.rml").string() + "'", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string job = (dir / "two.job.json").string();

    // estimate: each program, the change as the operator's step, the sum.
    r = runCaustic("-q estimate '" + job + "' --json '" + (dir / "e.json").string() + "'", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json e = nlohmann::json::parse(test::readBytes(dir / "e.json"));
    ASSERT_EQ(e["programs"].size(), 2u);
    EXPECT_EQ(e["programs"][0]["tool"], "flat end mill 3.175 mm");
    const auto names = [](const nlohmann::json& passes) {
        std::vector<std::string> out;
        for (const auto& p : passes)
            if (p["name"] != "(outside passes)") out.push_back(p["name"].get<std::string>());
        return out;
    };
    EXPECT_EQ(names(e["programs"][0]["passes"]), (std::vector<std::string>{"rough"}));
    EXPECT_EQ(names(e["programs"][1]["passes"]), (std::vector<std::string>{"rest", "fine"}));
    EXPECT_NEAR(e["time_s"].get<double>(),
                e["programs"][0]["time_s"].get<double>() + e["programs"][1]["time_s"].get<double>(), 1e-6);
    ASSERT_EQ(e["tool_changes"].size(), 1u);
    EXPECT_NE(e["tool_changes"][0]["operator"].get<std::string>().find("put in 'C2-171-010K'"), std::string::npos);

    // dry-run: without the end mill's file the job cannot be simulated; with it, both programs in order.
    r = runCaustic(
        "-q dry-run '" + job + "' -o '" + (dir / "two.pfm").string() + "' --plan '" + (dir / "p2").string() + "'",
        dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("give its tool file with --tool"), std::string::npos) << r.err;
    r = runCaustic("-q dry-run '" + job + "' -o '" + (dir / "two.pfm").string() + "' --plan '" + (dir / "p2").string() +
                       "' --tool " + flat,
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = runCaustic("-q dry-run '" + (dir / "one.rml").string() + "' -o '" + (dir / "one.pfm").string() + "' --plan '" +
                       (dir / "p1").string() + "'",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json d = nlohmann::json::parse(test::readBytes(dir / "two.dry-run.json"));
    ASSERT_EQ(d["programs"].size(), 2u);
    EXPECT_EQ(d["tool_changes"], 1);
    EXPECT_EQ(d["tool"], (nlohmann::json{"flat end mill 3.175 mm", "C2-171-010K"}));
    EXPECT_GT(d["programs"][0]["removed_mm3"].get<double>(), d["programs"][1]["removed_mm3"].get<double>());

    const Surface one = readSurface(dir / "one.pfm");
    const Surface two = readSurface(dir / "two.pfm");
    ASSERT_EQ(one.nx, two.nx);
    ASSERT_EQ(one.ny, two.ny);
    const double step = 1.0 / planner::Machine{}.rml_steps_per_mm;
    double worst = 0.0;
    for (int j = 0; j < one.ny; ++j)
        for (int i = 0; i < one.nx; ++i) worst = std::max(worst, std::abs(double(one.at(i, j)) - double(two.at(i, j))));
    EXPECT_LE(worst, step + 1e-6) << "the two-tool job's face differs from the single-tool job's by " << worst << " mm";
}

TEST(CliPlan, BadInputIsOneLineExitTwoNothingWritten) {
    TempDir dir;
    writeSurface(dir / "s.pfm", dimple());
    writeSurface(dir / "wide.pfm", makeSlab(700, 10, 1.0, 3.0));  // 700 mm: wider than the EGX-600
    writeBytes(dir / "tiny.toml", "[stock]\nsize_x_mm = 2\nsize_y_mm = 2\nthickness_mm = 8\n");
    writeBytes(dir / "thin.toml", "[stock]\nsize_x_mm = 50\nsize_y_mm = 50\nthickness_mm = 2.5\n");
    writeBytes(dir / "fat.toml",
               "[tool]\nshape = \"flat\"\ntip_diameter_mm = 6\nshank_diameter_mm = 3\nflute_length_mm = 5\n");
    writeBytes(dir / "nocone.toml", "[tool]\nshape = \"cone\"\ntip_diameter_mm = 0.13\nshank_diameter_mm = 4.36\n");
    writeBytes(dir / "zero.toml", "[tool]\ncone_angle_deg = 30\n[fine]\nstepover_mm = 0\n");
    const std::string s = test::quoted(dir / "s.pfm");
    const std::string out = std::string(" -o ").append(test::quoted(dir / "plan"));
    const std::vector<std::pair<std::string, std::string>> cases = {
        {s + " --stock '" + (dir / "tiny.toml").string() + "'", "larger than the stock"},
        {test::quoted(dir / "wide.pfm"), "larger than the envelope"},
        {s + " --stock '" + (dir / "thin.toml").string() + "'", "deeper than the stock"},
        {s + " --tool '" + (dir / "fat.toml").string() + "'", "wider than its shank"},
        {s + " --tool '" + (dir / "nocone.toml").string() + "'", "cone_angle_deg"},
        {s + " --tool '" + (dir / "zero.toml").string() + "'", "fine.stepover_mm"},
        {s + " --fine-stepover-mm -0.02", "fine.stepover_mm"},
        {s + " --draft-stepover-mm 0", "draft.stepover_mm"},
        {s + " --axis z", "--axis"},
        {s + " --tolerance-mm 0.01", "tolerance"},
        {test::quoted(dir / "missing.pfm"), "missing"},
    };
    for (const auto& [args, expected] : cases) {
        const auto r = runCaustic("plan " + args + out, dir.path());
        EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("caustic: error: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(expected), std::string::npos) << args << "\n" << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "plan")) << args;
    }
}

}  // namespace
}  // namespace caustic
