#pragma once
// What a process killed by SIGINT, SIGTERM or SIGHUP leaves behind: nothing of
// its own making. Temporary files and staging directories are registered while
// they exist; the handler removes them with async-signal-safe calls only
// (unlink, openat, getdents64, unlinkat), then the process dies of the signal
// as it would have without the handler (exit status 128 + signal).

#include <filesystem>

namespace caustic {

// Installs the handler (once; later calls do nothing). A command that handles
// these signals itself (send's pause and abort) replaces it while it runs.
void installSignalCleanup();

// Registers a temporary file or directory (removed whole) for the handler while
// the object lives. Registering never fails: past the table's 64 slots a path is
// simply not cleaned up on a signal (the normal error paths still remove it).
class SignalCleanup {
  public:
    explicit SignalCleanup(const std::filesystem::path& path);
    ~SignalCleanup();
    SignalCleanup(const SignalCleanup&) = delete;
    SignalCleanup& operator=(const SignalCleanup&) = delete;

  private:
    int slot_ = -1;
};

}  // namespace caustic
