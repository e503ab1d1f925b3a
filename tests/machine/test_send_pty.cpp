// The byte path end to end: `caustic send` through a pseudo-terminal to a
// `caustic device-sim` process (the pty's flow control is XON/XOFF; see
// docs/machining.md's pty caveat: the device sends XOFF with room to spare, and the
// exact "never overflows" guarantee is tested in-process in test_streamer.cpp).
// Faults: a hang-up halfway then --resume, a stall, a device error, a second
// sender. Every wait is bounded.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <thread>

#include "caustic/machine/journal.h"
#include "caustic/machine/port_lock.h"
#include "caustic/machine/streamer.h"
#include "caustic/postproc/rml1_writer.h"
#include "postproc/postproc_test_support.h"
#include "machine/machine_test_support.h"
#include "test_support.h"

namespace caustic::machine {
namespace {

using namespace std::chrono_literals;

using namespace machine_test;

struct Job {
    test::TempDir dir;
    postproc::ParsedProgram parsed;
    std::filesystem::path program;
    std::vector<std::string> bodies;  // as the device logs them
    Job() {
        planner::Toolpath path;
        path.park_mm = {0.0, 0.0, 10.0};
        path.passes.push_back(test::rasterPass("fine", 20.0, 20.0, 6.0, 4.0, 0.05, 0.4));
        const postproc::Program p = postproc::writeRml1(path, test::egxOptions());
        parsed = postproc::parseProgram(postproc::Language::Rml1, p.text);
        program = dir / "job.rml";
        test::writeBytes(program, p.text);
        for (std::size_t k = 0; k < parsed.program.commands.size(); ++k) {
            std::string b = squeeze(parsed.program.bytes(k));
            if (!b.empty()) bodies.push_back(b);
        }
        ::setenv("CAUSTIC_LOCK_DIR", dir.path().c_str(), 1);
    }
    ~Job() { ::unsetenv("CAUSTIC_LOCK_DIR"); }
    std::vector<std::string> sim(std::vector<std::string> extra, const std::string& time_scale = "40") const {
        std::vector<std::string> a = {"device-sim",   "--port-file",  (dir / "port").string(), "--log",
                                      (dir / "log").string(), "--buffer-bytes", "98304", "--stop-free", "81920",
                                      "--resume-free", "86016", "--time-scale", time_scale, "--idle-exit-s", "20"};
        a.insert(a.end(), extra.begin(), extra.end());
        return a;
    }
    std::string send(const std::string& port, const std::string& extra = "") const {
        return "-q send '" + program.string() + "' --port " + port + " --flow xonxoff --reply-timeout-s 2 " + extra;
    }
};

TEST(SendPty, AWholeJobRunsOnTheDeviceProcessOnceAndInOrder) {
    Job job;
    // More than the XOFF point (16 KB in the buffer) by far; the buffer has 80 KB of room left
    // there for what the pty holds in flight (docs/machining.md).
    ASSERT_GT(job.parsed.program.text.size(), 48000u);
    Process sim(job.sim({}), job.dir / "sim.out");
    const std::string port = waitForPort(job.dir / "port");
    ASSERT_FALSE(port.empty());
    const auto r = test::runCaustic(job.send(port, "--journal '" + (job.dir / "j").string() + "'"), job.dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ::kill(sim.pid(), SIGTERM);
    sim.wait(5000ms);
    EXPECT_EQ(lines(test::readBytes(job.dir / "log")), job.bodies);
    EXPECT_EQ(test::readBytes(job.dir / "sim.out").find("OVERFLOW"), std::string::npos);
    EXPECT_TRUE(readJournal(job.dir / "j").finished);
}

TEST(SendPty, AHangUpHalfwayThenResumeFromTheJournal) {
    Job job;
    Process sim(job.sim({"--hangup-after", "700"}), job.dir / "sim.out");
    const std::string port = waitForPort(job.dir / "port");
    ASSERT_FALSE(port.empty());
    const std::string journal = (job.dir / "j").string();
    const auto first = test::runCaustic(job.send(port, "--journal '" + journal + "'"), job.dir.path());
    EXPECT_EQ(first.exit_code, 3) << first.err;
    EXPECT_NE(first.err.find("resume with --resume"), std::string::npos) << first.err;
    EXPECT_EQ(test::countLines(first.err), 1) << first.err;
    const std::size_t k = readJournal(journal).done;
    EXPECT_GT(k, 100u);
    EXPECT_LT(k, job.parsed.program.commands.size());
    // Without --resume an existing journal is refused.
    const std::string port2 = waitForPort(job.dir / "port", 2);
    ASSERT_FALSE(port2.empty());
    const auto refused = test::runCaustic(job.send(port2, "--journal '" + journal + "'"), job.dir.path());
    EXPECT_EQ(refused.exit_code, 2);
    EXPECT_NE(refused.err.find("resume with --resume"), std::string::npos) << refused.err;
    const auto second = test::runCaustic(job.send(port2, "--journal '" + journal + "' --resume"), job.dir.path());
    ASSERT_EQ(second.exit_code, 0) << second.err;
    ::kill(sim.pid(), SIGTERM);
    sim.wait(5000ms);
    EXPECT_TRUE(readJournal(journal).finished);
    // The executed sequence: the program up to some m >= k, the re-entry, the program from k.
    const std::vector<std::string> log = lines(test::readBytes(job.dir / "log"));
    const std::vector<std::string> reentry_raw =
        reentryCommands(job.parsed, k, planner::Machine{}, postproc::ReadOptions{}, StreamOptions{});
    std::vector<std::string> reentry;
    for (const auto& s : reentry_raw) reentry.push_back(squeeze(s));
    std::size_t kb = 0;  // bodies before command k
    for (std::size_t c = 0; c < k; ++c)
        if (!squeeze(job.parsed.program.bytes(c)).empty()) ++kb;
    auto at = std::search(log.begin(), log.end(), reentry.begin(), reentry.end());
    ASSERT_NE(at, log.end()) << "no re-entry in the log";
    const std::size_t m = static_cast<std::size_t>(at - log.begin());
    ASSERT_GE(m, kb);
    ASSERT_LE(m, job.bodies.size());
    EXPECT_TRUE(std::equal(log.begin(), at, job.bodies.begin()));
    EXPECT_EQ(std::vector<std::string>(at + static_cast<long>(reentry.size()), log.end()),
              std::vector<std::string>(job.bodies.begin() + static_cast<long>(kb), job.bodies.end()));
    // What ran twice ([k, m)) may run twice.
    std::size_t b = kb;
    for (std::size_t c = k; c < job.parsed.program.commands.size() && b < m; ++c) {
        if (squeeze(job.parsed.program.bytes(c)).empty()) continue;
        EXPECT_TRUE(job.parsed.program.commands[c].repeatable) << c;
        ++b;
    }
}

TEST(SendPty, AStalledDeviceEndsTheSendWithAMessageNotAHang) {
    Job job;
    Process sim(job.sim({"--stall-after", "150"}), job.dir / "sim.out");
    const std::string port = waitForPort(job.dir / "port");
    ASSERT_FALSE(port.empty());
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = test::runCaustic(job.send(port), job.dir.path());
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_NE(r.err.find("the device does not answer"), std::string::npos) << r.err;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 60s);
}

TEST(SendPty, ADeviceErrorNamesTheCommandAndItsLine) {
    Job job;
    Process sim(job.sim({"--error-at", "300", "--error-code", "13"}), job.dir / "sim.out");
    const std::string port = waitForPort(job.dir / "port");
    ASSERT_FALSE(port.empty());
    const auto r = test::runCaustic(job.send(port), job.dir.path());
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_NE(r.err.find("error 13"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("command 301 (line " + std::to_string(job.parsed.program.commands[300].line)), std::string::npos)
        << r.err;
    ::kill(sim.pid(), SIGTERM);
    sim.wait(5000ms);
    const std::vector<std::string> log = lines(test::readBytes(job.dir / "log"));
    ASSERT_GE(log.size(), 3u);
    EXPECT_EQ(std::vector<std::string>(log.end() - 3, log.end()), (std::vector<std::string>{"!PZ500,500", "PU", "!MC0"}));
}

TEST(SendPty, ASecondSenderOnTheSamePortIsRefusedNamingTheFirst) {
    Job job;
    Process sim(job.sim({}, "2"), job.dir / "sim.out");  // slow: the first sender stays a while
    const std::string port = waitForPort(job.dir / "port");
    ASSERT_FALSE(port.empty());
    Process first({"-q", "send", job.program.string(), "--port", port, "--flow", "xonxoff"}, job.dir / "first.out");
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (!lockHolder(port) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
    ASSERT_TRUE(lockHolder(port).has_value());
    const auto r = test::runCaustic(job.send(port), job.dir.path());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("in use by pid " + std::to_string(first.pid())), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("caustic -q send"), std::string::npos) << r.err;
    ::kill(first.pid(), SIGINT);  // the operator's Ctrl-C: a safe abort
    EXPECT_EQ(first.wait(30000ms), 3);
    EXPECT_NE(test::readBytes(job.dir / "first.out").find("aborted"), std::string::npos);
}

TEST(CliSend, BadInputIsOneLineAndExitTwo) {
    Job job;
    auto r = test::runCaustic("send '" + job.program.string() + "'", job.dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("give --port P or --simulate"), std::string::npos) << r.err;
    r = test::runCaustic("send '" + job.program.string() + "' --simulate --flow cts", job.dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--flow must be"), std::string::npos) << r.err;
    r = test::runCaustic("send '" + job.program.string() + "' --port /dev/ttyUSB97", job.dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("/dev/ttyUSB97: no such port"), std::string::npos) << r.err;
    r = test::runCaustic("send '" + job.program.string() + "' --simulate --resume", job.dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(test::countLines(r.err), 1);
}

TEST(CliSend, SimulateAndDryRunRunTheJob) {
    Job job;
    auto r = test::runCaustic("-q send '" + job.program.string() + "' --simulate --journal '" + (job.dir / "j").string() + "'",
                              job.dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(readJournal(job.dir / "j").finished);
    r = test::runCaustic("-q dry-run '" + job.program.string() + "' -o '" + (job.dir / "milled.pfm").string() + "'",
                         job.dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(test::readBytes(job.dir / "milled.json"));
    EXPECT_GT(j["simulated_time_s"].get<double>(), 10.0);
    EXPECT_GT(j["removed_mm3"].get<double>(), 0.1);
    EXPECT_EQ(j["commands"].get<std::size_t>(), job.parsed.program.commands.size());
    r = test::runCaustic("dry-run '" + job.program.string() + "' -o '" + (job.dir / "milled.png").string() + "'", job.dir.path());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("name it *.pfm"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace caustic::machine
