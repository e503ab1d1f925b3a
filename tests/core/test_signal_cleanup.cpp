// A process killed by SIGINT or SIGTERM removes the temporaries it registered
// (files and whole directory trees), leaves everything else, and still dies of
// the signal.

#include "caustic/core/io/signal_cleanup.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include "test_support.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

// Runs `body` in a child process and returns its wait status.
int inChild(const std::function<void()>& body) {
    const pid_t pid = ::fork();
    if (pid == 0) {
        body();
        ::_exit(0);  // not killed: the test sees exit status 0
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    return status;
}

TEST(SignalCleanup, AKilledProcessLeavesNoneOfItsTemporaries) {
    for (const int sig : {SIGINT, SIGTERM}) {
        TempDir dir;
        test::writeBytes(dir / "users.txt", "keep");
        const fs::path tmp = dir / "out.pfm.tmp-1-0";
        const fs::path stage = dir / ".run.partial-1";
        const int status = inChild([&] {
            installSignalCleanup();
            test::writeBytes(tmp, "half a file");
            fs::create_directories(stage / "report" / "deeper");
            for (int k = 0; k < 200; ++k) test::writeBytes(stage / "report" / std::to_string(k), "x");
            test::writeBytes(stage / "report" / "deeper" / "g", "y");
            const SignalCleanup a(tmp), b(stage);
            {
                const SignalCleanup gone(dir / "users.txt");  // unregistered again before the signal
            }
            ::raise(sig);
        });
        ASSERT_TRUE(WIFSIGNALED(status)) << "status " << status;
        EXPECT_EQ(WTERMSIG(status), sig);
        EXPECT_EQ(dir.files(), std::vector<std::string>{"users.txt"});
        EXPECT_EQ(test::readBytes(dir / "users.txt"), "keep");
    }
}

TEST(SignalCleanup, WithoutASignalNothingIsRemoved) {
    TempDir dir;
    const int status = inChild([&] {
        installSignalCleanup();
        test::writeBytes(dir / "a", "a");
        const SignalCleanup a(dir / "a");
    });
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(dir.files(), std::vector<std::string>{"a"});
}

}  // namespace
}  // namespace caustic
