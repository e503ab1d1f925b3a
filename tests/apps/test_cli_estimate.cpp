// `caustic estimate`: the figures of a posted program, and bad input.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "caustic/postproc/program_io.h"
#include "caustic/postproc/rml1_writer.h"
#include "postproc/postproc_test_support.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::runCaustic;
using test::TempDir;

TEST(CliEstimate, PassesTimesAndTheLinkWarning) {
    TempDir dir;
    const postproc::Program p = postproc::writeRml1(test::sampleToolpath(), test::egxOptions());
    postproc::writeProgramFiles(dir / "job.rml", p);
    const auto r = runCaustic(
        "estimate '" + (dir / "job.rml").string() + "' --json '" + (dir / "e.json").string() + "'", dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("pass 'fine': needs"), std::string::npos) << r.err;  // the link cannot keep up
    std::ifstream in(dir / "e.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_EQ(j["passes"].size(), 3u);
    EXPECT_EQ(j["passes"][0]["name"], "draft");
    EXPECT_EQ(j["passes"][1]["name"], "fine");
    EXPECT_FALSE(j["passes"][1]["link_keeps_up"].get<bool>());
    EXPECT_EQ(j["bytes"].get<double>(), static_cast<double>(p.text.size()));
    EXPECT_DOUBLE_EQ(j["link_capacity_bytes_s"].get<double>(), 960.0);
    EXPECT_GT(j["time_s"].get<double>(), 0.0);
}

TEST(CliEstimate, BadProgramsOneLineAndExit2) {
    TempDir dir;
    test::writeBytes(dir / "bad.nc", "G21\nG1 X1 F100\nG2 X3 Y4 I1\n");
    auto r = runCaustic("estimate '" + (dir / "bad.nc").string() + "'", dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("bad.nc: line 3, column 1: arcs"), std::string::npos) << r.err;
    EXPECT_EQ(test::countLines(r.err), 1);
    r = runCaustic("estimate '" + (dir / "bad.nc").string() + "' --format hpgl", dir.path());
    EXPECT_EQ(r.exit_code, 2);
    test::writeBytes(dir / "job.txt", "PA;");
    r = runCaustic("estimate '" + (dir / "job.txt").string() + "'", dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("unknown program type"), std::string::npos) << r.err;
    r = runCaustic("estimate '" + (dir / "job.txt").string() + "' --format rml", dir.path());
    EXPECT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace
}  // namespace caustic
