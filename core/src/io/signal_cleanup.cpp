#include "caustic/core/io/signal_cleanup.h"

#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>

namespace caustic {
namespace {

// A slot is free (0), being filled (1) or holds a path the handler removes (2).
struct Slot {
    std::atomic<int> state{0};
    char path[4096];
};
constexpr int kSlots = 64;
Slot g_slots[kSlots];
std::atomic<bool> g_installed{false};

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

// getdents64's record (not in glibc's headers).
struct LinuxDirent64 {
    std::uint64_t d_ino;
    std::int64_t d_off;
    unsigned short d_reclen;
    unsigned char d_type;
    char d_name[1];
};

bool isDot(const char* n) { return n[0] == '.' && (n[1] == 0 || (n[1] == '.' && n[2] == 0)); }

// Empties the directory open as `fd`, depth-first, with async-signal-safe calls
// only. Entries are removed while the directory is read, so it is read again
// from the start until a pass finds nothing.
void removeContents(int fd, int depth) {
    alignas(8) char buf[2048];
    for (int pass = 0; pass < 16; ++pass) {
        bool found = false;
        ::lseek(fd, 0, SEEK_SET);
        for (;;) {
            const long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
            if (n <= 0) break;
            for (long at = 0; at < n;) {
                const auto* d = reinterpret_cast<const LinuxDirent64*>(buf + at);
                at += d->d_reclen;
                if (isDot(d->d_name)) continue;
                found = true;
                if (::unlinkat(fd, d->d_name, 0) == 0 || (errno != EISDIR && errno != EPERM) || depth >= 32) continue;
                const int sub = ::openat(fd, d->d_name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
                if (sub >= 0) {
                    removeContents(sub, depth + 1);
                    ::close(sub);
                }
                ::unlinkat(fd, d->d_name, AT_REMOVEDIR);
            }
        }
        if (!found) return;
    }
}

void removePath(const char* path) {
    if (::unlink(path) == 0 || (errno != EISDIR && errno != EPERM)) return;
    const int fd = ::open(path, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd >= 0) {
        removeContents(fd, 0);
        ::close(fd);
    }
    ::rmdir(path);
}

extern "C" void cleanUpAndDie(int sig) {
    const int saved = errno;
    for (Slot& s : g_slots)
        if (s.state.load(std::memory_order_acquire) == 2) removePath(s.path);
    // Die of the signal, as without the handler: it is blocked while this runs,
    // so the raise takes effect when the handler returns.
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    ::sigemptyset(&dfl.sa_mask);
    ::sigaction(sig, &dfl, nullptr);
    ::raise(sig);
    errno = saved;
}

}  // namespace

void installSignalCleanup() {
    if (g_installed.exchange(true)) return;
    for (int sig : kSignals) {
        struct sigaction old {};
        ::sigaction(sig, nullptr, &old);
        if (old.sa_handler == SIG_IGN) continue;  // nohup's SIGHUP stays ignored
        struct sigaction sa {};
        sa.sa_handler = cleanUpAndDie;
        ::sigemptyset(&sa.sa_mask);
        for (int other : kSignals) ::sigaddset(&sa.sa_mask, other);  // one cleanup at a time
        ::sigaction(sig, &sa, nullptr);
    }
}

SignalCleanup::SignalCleanup(const std::filesystem::path& path) {
    std::error_code ec;
    const std::string abs = std::filesystem::absolute(path, ec).string();
    if (ec || abs.size() >= sizeof g_slots[0].path) return;
    for (int k = 0; k < kSlots; ++k) {
        int expected = 0;
        if (!g_slots[k].state.compare_exchange_strong(expected, 1)) continue;
        std::memcpy(g_slots[k].path, abs.c_str(), abs.size() + 1);
        g_slots[k].state.store(2, std::memory_order_release);
        slot_ = k;
        return;
    }
}

SignalCleanup::~SignalCleanup() {
    if (slot_ >= 0) g_slots[slot_].state.store(0, std::memory_order_release);
}

}  // namespace caustic
