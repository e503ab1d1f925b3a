#include "caustic/core/io/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <string>
#include <system_error>

#include "caustic/core/io/signal_cleanup.h"
#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"

namespace caustic {

void writeStreamAtomically(const std::filesystem::path& target, const std::function<bool(std::ostream&)>& write) {
    namespace fs = std::filesystem;
    static std::atomic<unsigned> counter{0};
    std::error_code ec;
    // A device, a FIFO or a directory is never replaced by a regular file; a
    // symlink to a file keeps pointing at it, and the file it names is replaced.
    requireReplaceableOutput(target);
    fs::path path = target;
    if (fs::is_symlink(fs::symlink_status(target, ec))) {
        path = fs::canonical(target, ec);
        if (ec) throw InputError(target.string() + ": cannot follow the symlink: " + ec.message());
    }
    if (path.has_parent_path()) {
        fs::create_directories(path.parent_path(), ec);
        if (ec) throw InputError(path.string() + ": cannot create directory: " + ec.message());
    }
    fs::path tmp = path;
    tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    const SignalCleanup on_signal(tmp);
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw InputError(path.string() + ": cannot open for writing");
        bool ok = false;
        try {
            ok = write(out);
        } catch (...) {
            out.close();
            fs::remove(tmp, ec);
            throw;
        }
        out.flush();
        if (!ok || !out) {
            out.close();
            fs::remove(tmp, ec);
            throw InputError(path.string() + ": write failed" + (ok ? " (disk full?)" : ""));
        }
    }
    fs::rename(tmp, path, ec);
    if (ec) {
        std::error_code ignored;
        fs::remove(tmp, ignored);
        throw InputError(path.string() + ": cannot rename temporary file into place: " + ec.message());
    }
}

void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
    writeStreamAtomically(path, [&](std::ostream& out) {
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        return true;
    });
}

}  // namespace caustic
