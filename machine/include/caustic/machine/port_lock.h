#pragma once
// One sender per mill. A lock file per port, held with flock(2) for as long as
// the sender runs and released by the kernel if it dies; it holds the holder's
// pid and command line, so that a second sender is told who has the port. It is
// removed when the sender ends. The directory is world-writable: the file is
// created O_EXCL and never followed through a symlink; an existing one that is
// not a regular file of this user with a single link is refused.

#include <filesystem>
#include <optional>
#include <string>

namespace caustic::machine {

// The lock file's directory: /run/lock when it is writable, else the system's
// temporary directory. CAUSTIC_LOCK_DIR overrides both (tests).
std::filesystem::path lockDirectory();
// The lock file for a port: its canonical path with '/' as '_', e.g.
// /run/lock/caustic-dev_ttyUSB0.lock.
std::filesystem::path lockFilePath(const std::string& port);

class PortLock {
  public:
    // Takes the port's lock, recording `holder` (the command line, say) and
    // the pid. Throws InputError naming the holder when another process has
    // it, or the lock file when it cannot be created or is not one we made.
    PortLock(const std::string& port, const std::string& holder);
    ~PortLock();
    PortLock(const PortLock&) = delete;
    PortLock& operator=(const PortLock&) = delete;

    const std::filesystem::path& file() const { return file_; }

  private:
    int fd_ = -1;
    std::filesystem::path file_;
};

// Who holds the port's lock now ("pid 1234: caustic send job.rml"), if anyone.
std::optional<std::string> lockHolder(const std::string& port);

}  // namespace caustic::machine
