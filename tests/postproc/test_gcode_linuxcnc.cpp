// The G-code writer read by an independent interpreter: LinuxCNC's standalone
// rs274 (Debian's linuxcnc-uspace, in the Makefile's PACKAGES). Its canonical
// calls, STRAIGHT_TRAVERSE and STRAIGHT_FEED, must be our parser's moves.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <regex>
#include <sstream>

#include "caustic/postproc/gcode_writer.h"
#include "caustic/postproc/program_reader.h"
#include "postproc/postproc_test_support.h"
#include "test_support.h"

using namespace caustic;
using namespace caustic::postproc;

TEST(GcodeLinuxCnc, Rs274ReadsTheProgramAsOurParserDoes) {
    if (std::system("command -v rs274 > /dev/null 2>&1") != 0)
        GTEST_SKIP() << "rs274 (linuxcnc-uspace) is not installed; `make test` installs it";
    test::TempDir dir;
    const Program p = writeGcode(test::sampleToolpath(false), test::egxOptions());
    test::writeBytes(dir / "job.nc", p.text);
    const std::string cmd =
        "cd '" + dir.path().string() + "' && rs274 -g job.nc canon.txt < /dev/null > rs274.log 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << test::readBytes(dir / "rs274.log");
    const std::string canon = test::readBytes(dir / "canon.txt");
    EXPECT_EQ(canon.find("error"), std::string::npos) << canon.substr(0, 2000);

    const ParsedProgram ours = parseProgram(Language::Gcode, p.text);
    ASSERT_TRUE(ours.errors.empty());
    std::istringstream lines(canon);
    std::string line;
    const std::regex move(R"((STRAIGHT_TRAVERSE|STRAIGHT_FEED)\(([-0-9.]+), ([-0-9.]+), ([-0-9.]+))");
    const std::regex feed(R"(SET_FEED_RATE\(([-0-9.]+)\))");
    std::size_t k = 0, end_seen = 0;
    double feed_mm_min = 0.0;
    while (std::getline(lines, line)) {
        std::smatch m;
        if (std::regex_search(line, m, feed)) feed_mm_min = std::stod(m[1]);
        if (line.find("PROGRAM_END") != std::string::npos) ++end_seen;
        if (!std::regex_search(line, m, move)) continue;
        ASSERT_LT(k, ours.moves.size()) << "rs274 has more moves than our parser: " << line;
        const CanonicalMove& c = ours.moves[k];
        const bool rapid = m[1] == "STRAIGHT_TRAVERSE";
        EXPECT_EQ(rapid, c.motion == Motion::Rapid) << "move " << k << ": " << line;
        EXPECT_NEAR(std::stod(m[2]), c.to_mm.x_mm, 1e-4) << "move " << k << ": " << line;
        EXPECT_NEAR(std::stod(m[3]), c.to_mm.y_mm, 1e-4) << "move " << k << ": " << line;
        EXPECT_NEAR(std::stod(m[4]), c.to_mm.z_mm, 1e-4) << "move " << k << ": " << line;
        if (!rapid) {
            EXPECT_NEAR(feed_mm_min / 60.0, c.feed_mm_s, 1e-6) << "move " << k;
        }
        ++k;
    }
    EXPECT_EQ(k, ours.moves.size());
    EXPECT_EQ(end_seen, 1u);
}
