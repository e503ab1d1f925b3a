#pragma once
// Helpers for the tests of the byte path: a background `caustic` process (a
// device-sim, a sender), the pty a device-sim opened, and the device's log.

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "test_support.h"

namespace caustic::machine::test_pty {

using namespace std::chrono_literals;
namespace test = caustic::test;

// A background `caustic` process, killed if still running when it goes out of scope.
class Process {
  public:
    Process(const std::vector<std::string>& args, const std::filesystem::path& out) {
        pid_ = ::fork();
        if (pid_ == 0) {
            const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            ::dup2(fd, 1);
            ::dup2(fd, 2);
            std::vector<char*> argv;
            argv.push_back(const_cast<char*>(CAUSTIC_BINARY));
            for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
            argv.push_back(nullptr);
            ::execv(CAUSTIC_BINARY, argv.data());
            _exit(127);
        }
    }
    ~Process() {
        if (pid_ > 0 && !exited_) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
    }
    // The exit code, or -1 if it did not end within `timeout` (then it is killed).
    int wait(std::chrono::milliseconds timeout) {
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        while (std::chrono::steady_clock::now() < deadline) {
            int status = 0;
            if (::waitpid(pid_, &status, WNOHANG) == pid_) {
                exited_ = true;
                return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
            }
            std::this_thread::sleep_for(10ms);
        }
        return -1;
    }
    pid_t pid() const { return pid_; }

  private:
    pid_t pid_ = -1;
    bool exited_ = false;
};

// The newest pty of the device-sim once it has opened at least `sessions` of them.
inline std::string waitForPort(const std::filesystem::path& file, std::size_t sessions = 1) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < deadline) {
        const std::string s = std::filesystem::exists(file) ? test::readBytes(file) : "";
        const std::size_t n = static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
        if (n >= sessions) {
            const std::size_t end = s.find_last_of('\n');
            const std::size_t begin = s.find_last_of('\n', end - 1);
            return s.substr(begin == std::string::npos ? 0 : begin + 1, end - (begin == std::string::npos ? 0 : begin + 1));
        }
        std::this_thread::sleep_for(10ms);
    }
    return "";
}

inline std::string squeeze(std::string_view s) {
    std::string out;
    for (char c : s)
        if (c != ' ' && c != '\t' && c != '\r' && c != '\n') out.push_back(c);
    if (!out.empty() && out.back() == ';') out.pop_back();
    return out;
}

inline std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::size_t a = 0;
    while (a < text.size()) {
        const std::size_t b = text.find('\n', a);
        out.push_back(text.substr(a, b == std::string::npos ? std::string::npos : b - a));
        if (b == std::string::npos) break;
        a = b + 1;
    }
    return out;
}

}  // namespace caustic::machine::test_pty
