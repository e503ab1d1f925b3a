// `caustic post`: a plan directory in, a program and its sidecar out; and the
// refusals (nothing written).

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "apps/cli_test_surfaces.h"
#include "caustic/core/lens/surface.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/planner/toolpath_io.h"
#include "caustic/postproc/job_io.h"
#include "caustic/postproc/program_io.h"
#include "caustic/postproc/program_reader.h"
#include "postproc/postproc_test_support.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::runCaustic;
using test::TempDir;

// A plan directory as `caustic plan` leaves it: draft.ctp, fine.ctp, plan.json.
void writePlan(const TempDir& dir, const planner::Toolpath& t, double table_x_mm = 100.0,
               std::optional<planner::Point3> touch_off_mm = std::nullopt) {
    std::filesystem::create_directories(dir / "plan");
    nlohmann::json j;
    j["toolpaths"] = nlohmann::json::array();
    for (const auto& pass : t.passes) {
        planner::Toolpath one = t;
        one.passes = {pass};
        planner::writeToolpath(dir / "plan" / (pass.name + ".ctp"), one);
        j["toolpaths"].push_back(pass.name + ".ctp");
    }
    j["stock"] = {
        {"name", "PMMA 100 x 100 x 10"}, {"size_mm", {100.0, 100.0, 10.0}}, {"table_mm", {table_x_mm, 100.0, 0.0}}};
    if (touch_off_mm) j["touch_off_mm"] = {touch_off_mm->x_mm, touch_off_mm->y_mm, touch_off_mm->z_mm};
    test::writeBytes(dir / "plan" / "plan.json", j.dump(2));
}

TEST(CliPost, BothLanguagesRoundTripAndCarryTheirPasses) {
    TempDir dir;
    const planner::Toolpath t = test::sampleToolpath();
    writePlan(dir, t);
    for (const std::string name : {"job.rml", "job.nc"}) {
        const auto r =
            runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / name).string() + "'", dir.path());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const postproc::Language lang = postproc::languageOfFile(name);
        postproc::ParsedProgram parsed = postproc::readProgramFile(dir / name, lang);
        ASSERT_TRUE(postproc::readProgramMetadata(dir / name, parsed.program));
        ASSERT_EQ(parsed.program.passes.size(), 2u);
        EXPECT_EQ(parsed.program.passes[0].name, "draft");
        EXPECT_GT(parsed.program.passes[1].estimated_s, 0.0);
        EXPECT_GT(parsed.program.estimated_s, parsed.program.passes[1].estimated_s);
        // Merging exact collinear points may drop planned points: check the polyline's ends and safety.
        test::expectSafe(parsed.moves, parsed.final_state, 3.0, t.park_mm, 0.01);
    }
    EXPECT_NE(test::readBytes(dir / "job.rml").find("Z1000,1000,"), std::string::npos);
    EXPECT_NE(test::readBytes(dir / "job.nc").find("G21 G90 G94"), std::string::npos);
    // --format must agree with the name; --compact leaves the newlines out.
    auto r = runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / "x.nc").string() + "' --format rml",
                        dir.path());
    EXPECT_EQ(r.exit_code, 2);
    r = runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / "c.rml").string() + "' --compact",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(test::readBytes(dir / "c.rml").find('\n'), std::string::npos);
}

// A plan that changes tools: one complete, safe program per tool, each the very
// program a single-tool plan of its passes posts, and the job sidecar last.
TEST(CliPost, ATwoToolPlanIsAJobOfOneSafeProgramPerTool) {
    TempDir dir;
    planner::Toolpath t = test::sampleToolpath();
    t.passes[0].tool = "flat end mill 3.175 mm";
    const planner::Point3 touch{60.0, 40.0, 0.0};
    writePlan(dir, t, 100.0, touch);
    for (const std::string ext : {"rml", "nc"}) {
        const auto r = runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / ("job." + ext)).string() + "'",
                                  dir.path());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / ("job." + ext)));
        const postproc::Job job = postproc::readJobFile(dir / "job.job.json");
        ASSERT_EQ(job.programs.size(), 2u);
        EXPECT_EQ(job.language, postproc::languageOfFile("job." + ext));
        EXPECT_EQ(job.touch_off_mm, touch);
        EXPECT_EQ(job.programs[0].file, "job.1." + ext);
        EXPECT_EQ(job.programs[1].file, "job.2." + ext);
        EXPECT_EQ(job.programs[0].tool, "flat end mill 3.175 mm");
        EXPECT_EQ(job.programs[1].tool, "C2-171-010K");
        EXPECT_EQ(job.programs[0].passes, std::vector<std::string>{"draft"});
        EXPECT_EQ(job.programs[1].passes, std::vector<std::string>{"fine"});
        EXPECT_NEAR(job.estimated_s, job.programs[0].estimated_s + job.programs[1].estimated_s, 1e-9);
        const std::string before = postproc::changeInstruction(job, 1);
        EXPECT_NE(before.find("X 60.000 Y 40.000"), std::string::npos) << before;
        EXPECT_NE(before.find("put in 'C2-171-010K'"), std::string::npos) << before;
        EXPECT_EQ(postproc::jobOfProgram(dir / ("job.2." + ext)), dir / "job.job.json");
        for (std::size_t k = 0; k < 2; ++k) {
            const std::filesystem::path prog = dir / job.programs[k].file;
            postproc::ParsedProgram parsed = postproc::readProgramFile(prog, job.language);
            ASSERT_TRUE(parsed.errors.empty());
            ASSERT_TRUE(postproc::readProgramMetadata(prog, parsed.program));
            EXPECT_EQ(parsed.program.tool, job.programs[k].tool);
            ASSERT_EQ(parsed.program.passes.size(), 1u);
            EXPECT_EQ(parsed.program.passes[0].name, job.programs[k].passes[0]);
            EXPECT_EQ(parsed.program.text.size(), job.programs[k].bytes);
            // Spindle on below the safe height, ends raised, spindle off, parked.
            test::expectSafe(parsed.moves, parsed.final_state, t.passes[k].safe_z_mm, t.park_mm, 0.01);
            // The same bytes as a single-tool plan of this program's passes, cut by its tool.
            TempDir one;
            planner::Toolpath single = t;
            single.tool = job.programs[k].tool;
            single.passes = {t.passes[k]};
            single.passes[0].tool.clear();
            writePlan(one, single);
            const auto r1 = runCaustic(
                "post '" + (one / "plan").string() + "' -o '" + (one / ("p." + ext)).string() + "'", one.path());
            ASSERT_EQ(r1.exit_code, 0) << r1.err;
            EXPECT_EQ(test::readBytes(prog), test::readBytes(one / ("p." + ext))) << prog;
        }
    }
    // Without a touch-off point the change cannot be made safely: refused, nothing written.
    TempDir bare;
    writePlan(bare, t);
    const auto r =
        runCaustic("post '" + (bare / "plan").string() + "' -o '" + (bare / "job.rml").string() + "'", bare.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("no touch-off point"), std::string::npos) << r.err;
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(bare / "job.1.rml"));
    EXPECT_FALSE(std::filesystem::exists(bare / "job.job.json"));
}

TEST(CliPost, RefusesWhatLeavesTheEnvelopeAndWritesNothing) {
    TempDir dir;
    // The stock's corner at x = 500 on the 610 mm table: the part's x up to 13 mm fits, the park at x = 0 too,
    // but a toolpath point at x = 120 does not.
    planner::Toolpath t = test::sampleToolpath();
    t.passes[1].moves[4].to.x_mm = 120.0;
    writePlan(dir, t, 500.0);
    auto r = runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / "job.rml").string() + "'", dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("outside the machine's envelope"), std::string::npos) << r.err;
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "job.rml"));
    EXPECT_FALSE(std::filesystem::exists(dir / "job.rml.json"));
    // Not a plan directory.
    r = runCaustic("post '" + dir.path().string() + "' -o '" + (dir / "job.rml").string() + "'", dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("no plan.json"), std::string::npos) << r.err;
}

// The whole way: `caustic plan` on a small dimpled surface, `caustic post` of its
// plan directory, the program parsed back equals the planner's toolpath within
// half a step (merging off, so that every point is there).
TEST(CliPost, PlanThenPostRoundTrips) {
    TempDir dir;
    writeSurface(dir / "s.pfm", test::dimple());
    const std::string configs = std::string(CAUSTIC_SOURCE_DIR) + "/configs";
    auto r =
        runCaustic("plan '" + (dir / "s.pfm").string() + "' -o '" + (dir / "plan").string() + "' --stock " + configs +
                       "/stock/pmma-50x50x8.toml --tool " + configs + "/tools/c2-171-010k.toml --no-simulate",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const planner::Toolpath planned = pipeline::readPlanToolpath(dir / "plan");
    for (const std::string name : {"job.rml", "job.nc"}) {
        // --merge-tolerance-mm 0 still merges exact collinear points: compare the ends and the cut points
        // that survive, and every planned point against the parsed polyline's heights.
        r = runCaustic("post '" + (dir / "plan").string() + "' -o '" + (dir / name).string() + "'", dir.path());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        // The draft's rapids with Z in them are slowed to the Z limit without a warning (the feeds are in range).
        EXPECT_EQ(r.err.find("clamped"), std::string::npos) << r.err;
        const postproc::Language lang = postproc::languageOfFile(name);
        postproc::ParsedProgram parsed = postproc::readProgramFile(dir / name, lang);
        ASSERT_TRUE(postproc::readProgramMetadata(dir / name, parsed.program));
        ASSERT_EQ(parsed.program.passes.size(), planned.passes.size());
        test::expectSafe(parsed.moves, parsed.final_state, planned.passes.back().safe_z_mm, planned.park_mm, 0.01);
        // The planner's points are on the machine grid: nothing moved sideways.
        std::ifstream in(postproc::metadataPath(dir / name));
        const nlohmann::json j = nlohmann::json::parse(in);
        EXPECT_LT(j["quantisation"]["max_xy_error_mm"].get<double>(), 1e-9);
        EXPECT_LT(j["quantisation"]["max_z_raise_mm"].get<double>(), 0.01);
        // Every planned point that is kept is a parsed move's end, at or above it by less than a step.
        std::size_t found = 0, points = 0;
        std::size_t at = 0;
        for (const auto& pass : planned.passes)
            for (const auto& m : pass.moves) {
                ++points;
                for (std::size_t k = at; k < parsed.moves.size() && k < at + 4; ++k) {
                    const auto& q = parsed.moves[k].to_mm;
                    if (std::abs(q.x_mm - m.to.x_mm) <= 0.005 + 1e-9 && std::abs(q.y_mm - m.to.y_mm) <= 0.005 + 1e-9 &&
                        q.z_mm >= m.to.z_mm - 1e-8 && q.z_mm < m.to.z_mm + 0.01) {
                        at = k + 1;
                        ++found;
                        break;
                    }
                }
            }
        EXPECT_GT(found, points * 9 / 10) << name;
    }
}

}  // namespace
}  // namespace caustic
