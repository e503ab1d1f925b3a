#include "caustic/machine/port_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "caustic/core/util/error.h"

namespace caustic::machine {
namespace {

std::string readAll(int fd) {
    std::string s;
    char buf[512];
    ::lseek(fd, 0, SEEK_SET);
    for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n <= 0) break;
        s.append(buf, static_cast<std::size_t>(n));
    }
    while (!s.empty() && (s.back() == '\n' || s.back() == '\0')) s.pop_back();
    return s;
}

std::string holderText(std::string contents) {
    return contents.empty() ? "another process (it has not written its name yet)" : contents;
}

}  // namespace

std::filesystem::path lockDirectory() {
    if (const char* dir = std::getenv("CAUSTIC_LOCK_DIR"); dir && *dir) return dir;
    if (::access("/run/lock", W_OK) == 0) return "/run/lock";
    return std::filesystem::temp_directory_path();
}

std::filesystem::path lockFilePath(const std::string& port) {
    std::error_code ec;
    std::filesystem::path canonical = std::filesystem::weakly_canonical(port, ec);
    std::string key = ec ? port : canonical.string();
    while (!key.empty() && key.front() == '/') key.erase(0, 1);
    for (char& c : key)
        if (c == '/' || c == ' ') c = '_';
    return lockDirectory() / ("caustic-" + key + ".lock");
}

PortLock::PortLock(const std::string& port, const std::string& holder) : file_(lockFilePath(port)) {
    fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(file_.string() + ": cannot create the lock file for " + port + " (" + std::strerror(errno) + ")");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const int e = errno;
        const std::string who = e == EWOULDBLOCK ? holderText(readAll(fd_)) : std::string();
        ::close(fd_);
        fd_ = -1;
        if (e == EWOULDBLOCK)
            throw InputError(port + " is in use by " + who + " (lock " + file_.string() + ")");
        throw InputError(file_.string() + ": cannot lock (" + std::strerror(e) + ")");
    }
    const std::string text = "pid " + std::to_string(::getpid()) + ": " + holder + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
        // The lock is held all the same; only the holder's name is missing.
    }
}

PortLock::~PortLock() {
    if (fd_ < 0) return;
    if (::ftruncate(fd_, 0) != 0) {
    }
    ::close(fd_);  // releases the flock
}

std::optional<std::string> lockHolder(const std::string& port) {
    const std::filesystem::path file = lockFilePath(port);
    const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return std::nullopt;
    std::optional<std::string> who;
    if (::flock(fd, LOCK_SH | LOCK_NB) == 0) ::flock(fd, LOCK_UN);
    else who = holderText(readAll(fd));
    ::close(fd);
    return who;
}

}  // namespace caustic::machine
