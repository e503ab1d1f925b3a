// `caustic run` with a roughing tool ([mill] rough_tool): the small job roughed with the
// 3.175 mm end mill, a job of one program per tool in both languages (the programs
// `caustic post` writes of the same plan), estimated and dry-run as a whole; the report
// shows each tool's passes, times, the tool change and the total; the as-milled face is
// the single-tool run's within one machine step. And a bad roughing tool: one line, exit 2.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "caustic/core/lens/surface.h"
#include "caustic/core/util/format.h"
#include "caustic/planner/machine.h"
#include "caustic/planner/toolpath_io.h"
#include "caustic/postproc/job_io.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::readBytes;
using test::runCaustic;
using test::TempDir;
using test::writeBytes;

const std::string kSource = CAUSTIC_SOURCE_DIR;
const std::string kFlat = "flat end mill 3.175 mm";

// configs/jobs/small.toml with its paths made absolute, on the 50 x 50 mm block (the
// 30 mm one leaves no uncut strip beside the cutters' reach to touch off on), and `mill`
// added to its [mill] table.
std::string smallJob(const std::string& mill) {
    std::string text = readBytes(kSource + "/configs/jobs/small.toml");
    const std::string stock = "pmma-30x30x10.toml";
    EXPECT_NE(text.find(stock), std::string::npos);
    text.replace(text.find(stock), stock.size(), "pmma-50x50x8.toml");
    for (std::size_t at = text.find("\"../"); at != std::string::npos; at = text.find("\"../", at))
        text.replace(at + 1, 3, kSource + "/configs/");
    const std::size_t at = text.find("[mill]\n");
    EXPECT_NE(at, std::string::npos);
    text.insert(at + 7, mill);
    return text;
}

std::string roughToolLine(const std::filesystem::path& tool) {
    std::string line = "rough_tool = \"";
    line += tool.string();
    line += "\"\n";
    return line;
}

nlohmann::json readJson(const std::filesystem::path& p) { return nlohmann::json::parse(readBytes(p)); }

TEST(CliRunTwoTools, ARoughingToolRunsAJobOfOneProgramPerToolAndReportsEachToolAndTheChange) {
    TempDir dir;
    writeBytes(dir / "two.toml", smallJob(roughToolLine(kSource + "/configs/tools/flat-3.175mm.toml")));
    // The single tool's run is the comparison of faces only: no wave check (CliRun's holds it).
    std::string one_job = smallJob("");
    const std::string wave = "wave_patches = 1";
    ASSERT_NE(one_job.find(wave), std::string::npos);
    one_job.replace(one_job.find(wave), wave.size(), "wave_patches = 0");
    writeBytes(dir / "one.toml", one_job);
    const std::string image = test::quoted(kSource + "/examples/letter-f.png");
    const auto out = dir / "two", single = dir / "one";
    auto r = runCaustic(
        "run " + image + " -o " + test::quoted(out) + " --job " + test::quoted(dir / "two.toml") + " -q", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "");
    r = runCaustic("run " + image + " -o " + test::quoted(single) + " --job " + test::quoted(dir / "one.toml") + " -q",
                   dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;

    // The wave check's windows are swept on what the end mill left: it ran, on the job's last program.
    EXPECT_EQ(readJson(out / "run.json")["wave_check"]["patches"].size(), 1u);
    EXPECT_FALSE(readJson(single / "run.json").contains("wave_check"));

    // The plan: rough with the end mill, rest and fine with the cutter.
    const nlohmann::json plan = readJson(out / "plan/plan.json");
    EXPECT_EQ(plan["toolpaths"], (nlohmann::json{"rough.ctp", "rest.ctp", "fine.ctp"}));
    EXPECT_EQ(plan["rough_tool"]["name"], kFlat);
    // The lattice fine pass may lie up to its band's micron below the compensated path; the others never.
    for (const auto& p : plan["passes"])
        EXPECT_LE(p["gouge"]["max_mm"].get<double>(), p["name"] == "fine" ? 0.001 + 1e-9 : 1e-6) << p["name"];

    // One program per tool in each language, and no single program.
    for (const char* f : {"job.1.rml", "job.1.rml.json", "job.2.rml", "job.2.rml.json", "job.job.json",
                          "gcode/job.1.nc", "gcode/job.1.nc.json", "gcode/job.2.nc", "gcode/job.2.nc.json",
                          "gcode/job.job.json", "plan/rough.png", "plan/rest.png", "plan/fine.png"})
        EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
    for (const char* f : {"job.rml", "job.nc", "plan/draft.ctp"}) EXPECT_FALSE(std::filesystem::exists(out / f)) << f;
    const postproc::Job rml = postproc::readJobFile(out / "job.job.json");
    const postproc::Job gcode = postproc::readJobFile(out / "gcode/job.job.json");
    ASSERT_EQ(rml.programs.size(), 2u);
    ASSERT_EQ(gcode.programs.size(), 2u);
    EXPECT_EQ(rml.language, postproc::Language::Rml1);
    EXPECT_EQ(gcode.language, postproc::Language::Gcode);
    EXPECT_EQ(rml.programs[0].tool, kFlat);
    EXPECT_EQ(rml.programs[1].tool, "C2-171-010K");
    EXPECT_EQ(rml.programs[0].passes, (std::vector<std::string>{"rough"}));
    EXPECT_EQ(rml.programs[1].passes, (std::vector<std::string>{"rest", "fine"}));
    EXPECT_EQ(gcode.programs[1].passes, rml.programs[1].passes);
    const nlohmann::json touch = {rml.touch_off_mm.x_mm, rml.touch_off_mm.y_mm, rml.touch_off_mm.z_mm};
    EXPECT_EQ(plan["touch_off_mm"], touch);
    EXPECT_EQ(gcode.touch_off_mm.x_mm, rml.touch_off_mm.x_mm);
    EXPECT_EQ(gcode.touch_off_mm.y_mm, rml.touch_off_mm.y_mm);

    // The programs are what `caustic post` writes of the same plan, byte for byte.
    for (const char* ext : {"rml", "nc"}) {
        const std::string program = std::string("post.") + ext;
        r = runCaustic("-q post " + test::quoted(out / "plan") + " -o " + test::quoted(dir / program), dir.path());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const std::string in_run = std::string(ext) == "rml" ? "" : "gcode/";
        for (const char* k : {"1", "2"})
            EXPECT_EQ(readBytes(dir / (std::string("post.") + k + "." + ext)),
                      readBytes(out / (in_run + "job." + k + "." + ext)))
                << ext << " " << k;
    }

    // The estimates: each program, the change as the operator's step, the sum.
    for (const char* f : {"estimate-rml.json", "estimate-gcode.json"}) {
        const nlohmann::json e = readJson(out / f);
        ASSERT_EQ(e["programs"].size(), 2u) << f;
        EXPECT_EQ(e["programs"][0]["tool"], kFlat);
        EXPECT_NEAR(e["time_s"].get<double>(),
                    e["programs"][0]["time_s"].get<double>() + e["programs"][1]["time_s"].get<double>(), 1e-6);
        ASSERT_EQ(e["tool_changes"].size(), 1u);
        EXPECT_NE(e["tool_changes"][0]["operator"].get<std::string>().find("put in 'C2-171-010K'"), std::string::npos);
    }
    const nlohmann::json e = readJson(out / "estimate-rml.json");
    EXPECT_EQ(e["job"], "job.job.json");
    EXPECT_EQ(e["programs"][1]["program"], "job.2.rml");
    EXPECT_EQ(readJson(out / "estimate-gcode.json")["programs"][1]["program"], "gcode/job.2.nc");

    // The dry run: both programs in order on one stock, each with its own tool.
    const nlohmann::json d = readJson(out / "milled.json");
    EXPECT_EQ(d["program"], "job.job.json");
    ASSERT_EQ(d["programs"].size(), 2u);
    EXPECT_EQ(d["tool"], (nlohmann::json{kFlat, "C2-171-010K"}));
    EXPECT_EQ(d["tool_changes"], 1);
    EXPECT_GT(d["programs"][0]["removed_mm3"].get<double>(), d["programs"][1]["removed_mm3"].get<double>());
    EXPECT_NEAR(d["removed_mm3"].get<double>(),
                d["programs"][0]["removed_mm3"].get<double>() + d["programs"][1]["removed_mm3"].get<double>(), 1e-6);

    // run.json: the roughing tool, each program's time and the change; the totals are the sums.
    const nlohmann::json j = readJson(out / "run.json");
    EXPECT_EQ(j["rough_tool"], kFlat);
    const nlohmann::json& jp = j["job_programs"];
    EXPECT_EQ(jp["rml"], "job.job.json");
    EXPECT_EQ(jp["gcode"], "gcode/job.job.json");
    EXPECT_EQ(jp["touch_off_mm"], touch);
    ASSERT_EQ(jp["programs"].size(), 2u);
    EXPECT_EQ(jp["programs"][0]["rml"], "job.1.rml");
    EXPECT_EQ(jp["programs"][1]["gcode"], "gcode/job.2.nc");
    EXPECT_NEAR(j["estimate_s"]["rml"].get<double>(), e["time_s"].get<double>(), 1e-6);
    EXPECT_NEAR(j["estimate_s"]["dry_run_simulated"].get<double>(), d["simulated_time_s"].get<double>(), 1e-6);
    EXPECT_NEAR(
        j["estimate_s"]["rml"].get<double>(),
        jp["programs"][0]["estimate_s"]["rml"].get<double>() + jp["programs"][1]["estimate_s"]["rml"].get<double>(),
        1e-6);
    ASSERT_EQ(jp["tool_changes"].size(), 1u);
    EXPECT_EQ(jp["tool_changes"][0]["before_program"], 2);

    // The report: each tool's passes and programs, the change with its touch-off point, the total.
    const std::string html = readBytes(out / "index.html");
    const std::string point = "X " + fixed(rml.touch_off_mm.x_mm, 3) + " Y " + fixed(rml.touch_off_mm.y_mm, 3);
    for (const std::string& needle :
         {std::string("with the flat end mill 3.175 mm then the C2-171-010K"), std::string("<td>tool change</td>"),
          std::string("program 1 (job.1.rml, gcode/job.1.nc)"), std::string("program 2 (job.2.rml, gcode/job.2.nc)"),
          std::string("<td>rough</td><td>flat end mill 3.175 mm</td>"),
          std::string("<td>rest</td><td>C2-171-010K</td>"), std::string("<td>total</td>"),
          std::string("put in &#39;C2-171-010K&#39;"), point,
          std::string("deepest cut below each pass&#39;s target: rough"),
          std::string("with the job gcode/job.job.json")})
        EXPECT_NE(html.find(needle), std::string::npos) << needle;

    // Both cut the same fine pass, so the as-milled faces agree within one machine step.
    EXPECT_EQ(planner::readToolpath(single / "plan" / "fine.ctp").passes.at(0).moves,
              planner::readToolpath(out / "plan" / "fine.ctp").passes.at(0).moves);
    const Surface one = readSurface(single / "milled-surface.pfm");
    const Surface two = readSurface(out / "milled-surface.pfm");
    ASSERT_EQ(one.nx, two.nx);
    ASSERT_EQ(one.ny, two.ny);
    const double step = planner::Machine{}.resolution_mm;
    double worst = 0.0;
    for (int jj = 0; jj < one.ny; ++jj)
        for (int i = 0; i < one.nx; ++i)
            worst = std::max(worst, std::abs(double(one.at(i, jj)) - double(two.at(i, jj))));
    std::printf("two tools against one: the as-milled faces differ by at most %.4f mm\n", worst);
    EXPECT_LE(worst, step + 1e-6);
}

TEST(CliRunTwoTools, ABadRoughingToolIsOneLineExitTwoNothingWritten) {
    TempDir dir;
    const std::string image = test::quoted(kSource + "/examples/letter-f.png");
    std::string cone = readBytes(kSource + "/configs/tools/c2-171-010k.toml");
    cone.replace(cone.find("name = "), 7, "name = \"a cone\" # ");
    writeBytes(dir / "cone.toml", cone);
    std::string thin = readBytes(kSource + "/configs/tools/flat-3.175mm.toml");
    thin.replace(thin.find("leave_mm = 0.2"), 14, "leave_mm = 0.1");
    writeBytes(dir / "thin.toml", thin);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {roughToolLine(dir / "nowhere.toml"), "nowhere.toml"},
        {roughToolLine(dir / "cone.toml"), "not a cone"},
        {roughToolLine(dir / "thin.toml"), "less than the finishing tool's"},
        {roughToolLine(kSource + "/configs/tools/c2-171-010k.toml"), "not a cone"},
        {"rough_tool = 3\n", "mill.rough_tool"},
    };
    for (const auto& [line, expected] : cases) {
        writeBytes(dir / "job.toml", smallJob(line));
        const auto r =
            runCaustic("run " + image + " -o " + test::quoted(dir / "out") + " --job " + test::quoted(dir / "job.toml"),
                       dir.path());
        EXPECT_EQ(r.exit_code, 2) << line << "\n" << r.err;
        EXPECT_EQ(test::countLines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find(expected), std::string::npos) << line << "\n" << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "out")) << line;
    }
}

}  // namespace
}  // namespace caustic
