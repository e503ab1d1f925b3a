// `caustic post`'s self-check of the lattice fine pass's band: measured on the
// program it writes, against the compensated path recomputed from the design
// surface the plan names, recorded in the sidecar; what it catches and what it
// refuses.

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "apps/cli_test_surfaces.h"
#include "caustic/core/io/json_file.h"
#include "caustic/core/lens/surface.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/mill.h"
#include "caustic/pipeline/plan_files.h"
#include "caustic/planner/plan.h"
#include "caustic/planner/toolpath_io.h"
#include "caustic/postproc/job_io.h"
#include "caustic/postproc/program_io.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::dimple;
using test::quoted;
using test::runCaustic;
using test::TempDir;

const std::string kConfigs = std::string(CAUSTIC_SOURCE_DIR) + "/configs";

std::string planArgs(const TempDir& dir, const std::string& extra) {
    std::string a = "plan ";
    a += quoted(dir / "s.pfm");
    a += " -o ";
    a += quoted(dir / "plan");
    a += " --stock " + kConfigs + "/stock/pmma-50x50x8.toml --tool " + kConfigs +
         "/tools/c2-171-010k.toml --no-simulate " + extra;
    return a;
}

test::RunResult post(const TempDir& dir, const std::string& output, const std::string& extra = "") {
    std::string a = "post ";
    a += quoted(dir / "plan");
    a += " -o ";
    a += quoted(dir / output);
    a += " " + extra;
    return runCaustic(a, dir.path());
}

// The sidecar's passes by name.
nlohmann::json sidecarPass(const std::filesystem::path& program, const std::string& name) {
    const nlohmann::json j = readJsonObjectFile(postproc::metadataPath(program), "a program sidecar");
    for (const auto& p : j.at("passes"))
        if (p.at("name") == name) return p;
    return nullptr;
}

// `post` alone records the band that `caustic run` measures (programBand, on the same plan
// computed in the test) bit for bit, in both languages, with the pass's commands and bytes;
// and the planner's own measure of the toolpath (plan.json) agrees.
TEST(CliPostBand, RecordsTheBandTheRunMeasures) {
    TempDir dir;
    const Surface s = dimple();
    writeSurface(dir / "s.pfm", s);
    auto r = runCaustic(planArgs(dir, "--no-draft"), dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json plan_json = readJsonObjectFile(dir / "plan" / "plan.json", "a plan");
    const nlohmann::json& lattice = plan_json.at("passes").back().at("lattice");
    ASSERT_TRUE(lattice.contains("band_check"));
    EXPECT_EQ(lattice.at("band_check").at("surface_file"), "../s.pfm");

    // The same plan in this process, as `caustic run` holds it.
    const planner::Machine machine;
    const planner::Tool tool = pipeline::readTool(kConfigs + "/tools/c2-171-010k.toml");
    const planner::Stock stock = pipeline::readStock(kConfigs + "/stock/pmma-50x50x8.toml", machine);
    planner::PlanOptions o;
    o.simulate = false;
    o.draft = false;
    const planner::Plan plan = planner::planSurface(s, machine, tool, stock, o, "s");
    ASSERT_TRUE(plan.lattice);
    ASSERT_FALSE(plan.compensated_between.empty());

    for (const std::string name : {"job.rml", "job.nc"}) {
        r = post(dir, name);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        EXPECT_EQ(r.err.find("cuts below its band"), std::string::npos) << r.err;
        const nlohmann::json fine = sidecarPass(dir / name, "fine");
        ASSERT_TRUE(fine.contains("band")) << fine.dump();
        const nlohmann::json& b = fine.at("band");

        pipeline::PostedJob job;
        job.programs.push_back(pipeline::post(plan.toolpath, machine, stock, postproc::languageOfFile(dir / name)));
        const std::optional<planner::BandMeasure> run_band = pipeline::programBand(plan, o, job);
        ASSERT_TRUE(run_band);
        EXPECT_EQ(b.at("max_above_um").get<double>(), run_band->max_above_mm * 1e3) << name;
        EXPECT_EQ(b.at("max_below_um").get<double>(), run_band->max_below_mm * 1e3) << name;
        EXPECT_EQ(b.at("line_mm").get<double>(), run_band->line_mm) << name;
        EXPECT_EQ(b.at("outside_band_mm").get<double>(), run_band->outside_mm) << name;
        EXPECT_EQ(b.at("moves").get<std::size_t>(), run_band->moves) << name;
        EXPECT_EQ(b.at("band_below_um").get<double>(), o.band.below_mm * 1e3);
        // Something was measured, both ways of the band.
        EXPECT_GT(run_band->line_mm, 100.0);
        EXPECT_GT(run_band->max_above_mm, 0.0);
        EXPECT_LE(run_band->max_below_mm, o.band.below_mm + 1e-9);
        // The planner's measure of its own toolpath: the program's vertices are the toolpath's lattice points.
        const nlohmann::json& planned = lattice.at("band_measured");
        EXPECT_NEAR(b.at("max_above_um").get<double>(), planned.at("max_above_um").get<double>(), 1e-6) << name;
        EXPECT_NEAR(b.at("max_below_um").get<double>(), planned.at("max_below_um").get<double>(), 1e-6) << name;
        EXPECT_NEAR(b.at("line_mm").get<double>(), planned.at("line_mm").get<double>(), 1e-6) << name;
        EXPECT_NEAR(b.at("outside_band_mm").get<double>(), planned.at("outside_band_mm").get<double>(), 1e-6) << name;
        // The pass's share of the program.
        const nlohmann::json all = readJsonObjectFile(postproc::metadataPath(dir / name), "a program sidecar");
        EXPECT_EQ(fine.at("commands").get<std::size_t>(),
                  fine.at("end_command").get<std::size_t>() - fine.at("first_command").get<std::size_t>());
        EXPECT_GT(fine.at("bytes").get<std::size_t>(), fine.at("commands").get<std::size_t>());
        EXPECT_LT(fine.at("bytes").get<std::size_t>(), all.at("bytes").get<std::size_t>());
        // Read back into the Program.
        postproc::ParsedProgram parsed = postproc::readProgramFile(dir / name, postproc::languageOfFile(dir / name));
        ASSERT_TRUE(postproc::readProgramMetadata(dir / name, parsed.program));
        ASSERT_TRUE(parsed.program.passes.back().band);
        EXPECT_NEAR(parsed.program.passes.back().band->measured.max_above_mm, run_band->max_above_mm, 1e-12);
    }
    // A run's plan directory (plan/ beside design/, as `caustic run` and `caustic coupon` name the
    // surface) is checked as well: the same band.
    std::filesystem::create_directories(dir / "run" / "design");
    writeSurface(dir / "run" / "design" / "s.pfm", s);
    pipeline::writePlanDirectory(dir / "run" / "plan", plan, machine, tool, stock, o, "design/s.pfm", s.pixel_mm);
    std::string args = "post ";
    args += quoted(dir / "run" / "plan");
    args += " -o ";
    args += quoted(dir / "run" / "job.rml");
    r = runCaustic(args, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(sidecarPass(dir / "run" / "job.rml", "fine").at("band"), sidecarPass(dir / "job.rml", "fine").at("band"));
}

// A toolpath edited after planning (one vertex of the fine pass a lattice step lower) is
// found: a warning and the sidecar's record, exit 0. A surface that is not the planned one
// or is not there is refused (exit 2, one line, nothing written), unless named or skipped.
// An older plan (no band_check) posts unchecked with a warning.
TEST(CliPostBand, CatchesAnEditedPlanAndRefusesAnotherSurface) {
    TempDir dir;
    Surface s = dimple();
    writeSurface(dir / "s.pfm", s);
    auto r = runCaustic(planArgs(dir, "--no-draft"), dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::filesystem::path fine_ctp = dir / "plan" / "fine.ctp";
    const std::string planned_fine = test::readBytes(fine_ctp);

    // A cut vertex in the middle of a line, inside the dimple, one step lower.
    planner::Toolpath t = planner::readToolpath(fine_ctp);
    auto& moves = t.passes[0].moves;
    std::size_t k = 0;
    double lowest = 0.0;
    for (std::size_t i = 1; i + 1 < moves.size(); ++i)
        if (moves[i].kind == planner::MoveKind::Cut && moves[i + 1].kind == planner::MoveKind::Cut &&
            moves[i - 1].kind == planner::MoveKind::Cut && moves[i].to.z_mm < lowest)
            lowest = moves[i].to.z_mm, k = i;
    ASSERT_GT(k, 0u);
    moves[k].to.z_mm -= 0.01;
    planner::writeToolpath(fine_ctp, t);
    r = post(dir, "edited.rml");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("cuts below its band"), std::string::npos) << r.err;
    const nlohmann::json band = sidecarPass(dir / "edited.rml", "fine").at("band");
    EXPECT_GT(band.at("max_below_um").get<double>(), 5.0);
    EXPECT_LE(band.at("max_below_um").get<double>(), 11.0 + 1e-6);  // a step below a vertex in the band
    EXPECT_GT(band.at("outside_band_mm").get<double>(), 0.0);
    test::writeBytes(fine_ctp, planned_fine);

    // The design changed since the plan: a stale plan, refused.
    const std::string planned_surface = test::readBytes(dir / "s.pfm");
    s.at(10, 10) += 0.05f;  // a bump on the flat: the tip path over it rises with it
    writeSurface(dir / "s.pfm", s);
    r = post(dir, "stale.rml");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("is not the surface"), std::string::npos) << r.err;
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "stale.rml"));
    EXPECT_FALSE(std::filesystem::exists(dir / "stale.rml.json"));
    // Another surface named: refused before any work.
    writeSurface(dir / "other.pfm", makeSlab(100, 100, 0.02, 3.0));
    r = post(dir, "other.rml", "--surface " + quoted(dir / "other.pfm"));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("another size or pixel"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "other.rml"));
    // Skipped on request: posted, no band recorded.
    r = post(dir, "skipped.rml", "--no-band-check");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(sidecarPass(dir / "skipped.rml", "fine").contains("band"));

    // The planned surface moved away: refused; found again with --surface.
    std::filesystem::create_directories(dir / "elsewhere");
    test::writeBytes(dir / "elsewhere" / "s.pfm", planned_surface);
    std::filesystem::copy_file(sidecarPath(dir / "s.pfm"), sidecarPath(dir / "elsewhere" / "s.pfm"));
    std::filesystem::remove(dir / "s.pfm");
    r = post(dir, "gone.rml");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("which is not there"), std::string::npos) << r.err;
    EXPECT_EQ(test::countLines(r.err), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "gone.rml"));
    r = post(dir, "found.nc", "--surface " + quoted(dir / "elsewhere" / "s.pfm"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(sidecarPass(dir / "found.nc", "fine").contains("band"));

    // An older plan: plan.json without band_check posts unchecked, saying so.
    nlohmann::json plan_json = readJsonObjectFile(dir / "plan" / "plan.json", "a plan");
    plan_json["passes"].back()["lattice"].erase("band_check");
    test::writeBytes(dir / "plan" / "plan.json", plan_json.dump(2));
    r = post(dir, "older.rml");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("older plan"), std::string::npos) << r.err;
    EXPECT_FALSE(sidecarPass(dir / "older.rml", "fine").contains("band"));
}

// A plan without the lattice pass records no band and says nothing of one. A two-tool plan:
// the program holding the fine pass carries its band, the roughing program none.
TEST(CliPostBand, NoLatticeNoBandAndAJobsFinePassProgram) {
    TempDir dir;
    writeSurface(dir / "s.pfm", dimple());
    auto r = runCaustic(planArgs(dir, "--no-draft --no-lattice"), dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = post(dir, "job.rml");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err.find("band"), std::string::npos) << r.err;
    const nlohmann::json fine = sidecarPass(dir / "job.rml", "fine");
    ASSERT_FALSE(fine.is_null());
    EXPECT_FALSE(fine.contains("band"));

    TempDir two;
    writeSurface(two / "s.pfm", dimple());
    r = runCaustic(planArgs(two, "--rough-tool " + kConfigs + "/tools/flat-3.175mm.toml"), two.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = post(two, "job.nc");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const postproc::Job job = postproc::readJobFile(two / "job.job.json");
    ASSERT_EQ(job.programs.size(), 2u);
    const nlohmann::json rough = sidecarPass(two / job.programs[0].file, "rough");
    ASSERT_FALSE(rough.is_null());
    EXPECT_FALSE(rough.contains("band"));
    const nlohmann::json finish = sidecarPass(two / job.programs[1].file, "fine");
    ASSERT_TRUE(finish.contains("band")) << finish.dump();
    EXPECT_LE(finish.at("band").at("max_below_um").get<double>(), 1.0 + 1e-6);
}

}  // namespace
}  // namespace caustic
