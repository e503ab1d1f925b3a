#include "caustic/machine/port_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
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

namespace {

bool sameFile(const struct stat& a, const struct stat& b) { return a.st_dev == b.st_dev && a.st_ino == b.st_ino; }

// Opens the lock file without following a symlink, creating it if it is not
// there; an existing one must be a regular file of this user with one link
// (the lock directory is world-writable: a planted symlink, hard link, FIFO or
// device must never be opened for writing, let alone truncated).
int openLockFile(const std::filesystem::path& file, const std::string& port) {
    int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd >= 0) return fd;
    if (errno != EEXIST)
        throw InputError(file.string() + ": cannot create the lock file for " + port + " (" + std::strerror(errno) +
                         ")");
    const std::string refuse = file.string() +
                               ": not a lock file this user made (a symlink, a hard link or another kind of file); "
                               "refusing to use it; remove it if it is stale";
    struct stat before {};
    if (::lstat(file.c_str(), &before) != 0) return -1;  // gone meanwhile: try again
    if (!S_ISREG(before.st_mode)) throw InputError(refuse);
    fd = ::open(file.c_str(), O_RDWR | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        if (errno == ENOENT) return -1;
        if (errno == ELOOP) throw InputError(refuse);
        throw InputError(file.string() + ": cannot open the lock file for " + port + " (" + std::strerror(errno) + ")");
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_uid != ::geteuid() || st.st_nlink != 1 ||
        !sameFile(st, before)) {
        ::close(fd);
        throw InputError(refuse);
    }
    return fd;
}

}  // namespace

PortLock::PortLock(const std::string& port, const std::string& holder) : file_(lockFilePath(port)) {
    for (int attempt = 0; attempt < 20 && fd_ < 0; ++attempt) {
        const int fd = openLockFile(file_, port);
        if (fd < 0) continue;
        if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
            const int e = errno;
            const std::string who = e == EWOULDBLOCK ? holderText(readAll(fd)) : std::string();
            ::close(fd);
            if (e == EWOULDBLOCK) throw InputError(port + " is in use by " + who + " (lock " + file_.string() + ")");
            throw InputError(file_.string() + ": cannot lock (" + std::strerror(e) + ")");
        }
        // The last holder removes the file when it ends: a lock on a file no longer at the name is none.
        struct stat held {
        }, named{};
        if (::fstat(fd, &held) != 0 || ::lstat(file_.c_str(), &named) != 0 || !sameFile(held, named)) {
            ::close(fd);
            continue;
        }
        fd_ = fd;
    }
    if (fd_ < 0) throw InputError(file_.string() + ": cannot lock: the lock file keeps changing");
    const std::string text = "pid " + std::to_string(::getpid()) + ": " + holder + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
        // The lock is held all the same; only the holder's name is missing.
    }
}

PortLock::~PortLock() {
    if (fd_ < 0) return;
    // Removed while held, so that no lock file is left behind for the port; a
    // sender that opened it meanwhile sees it is gone and takes a new one.
    struct stat held {
    }, named{};
    if (::fstat(fd_, &held) == 0 && ::lstat(file_.c_str(), &named) == 0 && sameFile(held, named))
        ::unlink(file_.c_str());
    ::close(fd_);  // releases the flock
}

std::optional<std::string> lockHolder(const std::string& port) {
    const std::filesystem::path file = lockFilePath(port);
    const int fd = ::open(file.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return std::nullopt;
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return std::nullopt;
    }
    std::optional<std::string> who;
    if (::flock(fd, LOCK_SH | LOCK_NB) == 0)
        ::flock(fd, LOCK_UN);
    else
        who = holderText(readAll(fd));
    ::close(fd);
    return who;
}

}  // namespace caustic::machine
