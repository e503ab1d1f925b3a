#include "caustic/core/io/user_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "caustic/core/util/error.h"

namespace caustic {
namespace {

[[noreturn]] void refuse(const std::filesystem::path& path, const std::string& why) {
    throw InputError(path.string() + ": " + why);
}

std::string notAFile(mode_t mode, std::string_view what) {
    return "is " + fileKindName(mode) + ", not " + std::string(what);
}

struct Fd {
    int fd = -1;
    ~Fd() {
        if (fd >= 0) ::close(fd);
    }
};

}  // namespace

std::string fileKindName(mode_t mode) {
    if (S_ISDIR(mode)) return "a directory";
    if (S_ISFIFO(mode)) return "a FIFO";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISSOCK(mode)) return "a socket";
    if (S_ISLNK(mode)) return "a symlink";
    if (S_ISREG(mode)) return "a regular file";
    return "not a regular file";
}

void requireRegularInput(const std::filesystem::path& path, std::string_view what) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        if (errno == ENOENT || errno == ENOTDIR) refuse(path, "no such file");
        refuse(path, std::string("cannot read: ") + std::strerror(errno));
    }
    if (!S_ISREG(st.st_mode)) refuse(path, notAFile(st.st_mode, what));
}

std::string readInputFile(const std::filesystem::path& path, std::string_view what, std::uint64_t max_bytes) {
    // O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
    Fd f{::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK)};
    if (f.fd < 0) {
        if (errno == ENOENT || errno == ENOTDIR) refuse(path, "no such file");
        const int err = errno;
        struct stat st {};
        if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
            refuse(path, notAFile(st.st_mode, what));  // a socket
        refuse(path, std::string("cannot open for reading: ") + std::strerror(err));
    }
    struct stat st {};
    if (::fstat(f.fd, &st) != 0) refuse(path, std::string("cannot read: ") + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) refuse(path, notAFile(st.st_mode, what));
    auto tooLarge = [&](std::uint64_t n) {
        refuse(path, "is " + std::to_string(n) + " bytes, more than the " + std::to_string(max_bytes) +
                         " allowed for " + std::string(what));
    };
    if (static_cast<std::uint64_t>(st.st_size) > max_bytes) tooLarge(static_cast<std::uint64_t>(st.st_size));
    std::string bytes(static_cast<std::size_t>(st.st_size), '\0');
    std::size_t have = 0;
    for (;;) {
        // A file that grows while read (or a /proc file of size 0) is read on, to the limit.
        if (have == bytes.size()) {
            if (bytes.size() > max_bytes) tooLarge(bytes.size());
            bytes.resize(std::min<std::uint64_t>(max_bytes + 1, std::max<std::size_t>(4096, 2 * bytes.size())));
        }
        const ssize_t n = ::read(f.fd, bytes.data() + have, bytes.size() - have);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) refuse(path, std::string("read error: ") + std::strerror(errno));
        if (n == 0) break;
        have += static_cast<std::size_t>(n);
    }
    if (have > max_bytes) tooLarge(have);
    bytes.resize(have);
    return bytes;
}

std::optional<FileIdentity> fileIdentity(const std::filesystem::path& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return std::nullopt;
    return FileIdentity{st.st_dev, st.st_ino};
}

void requireReplaceableOutput(const std::filesystem::path& path) {
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0) return;  // absent: it is created
    if (S_ISLNK(st.st_mode) && ::stat(path.c_str(), &st) != 0)
        refuse(path, "is a symlink to nothing; refusing to write through it");
    if (!S_ISREG(st.st_mode)) refuse(path, "exists and is " + fileKindName(st.st_mode) + "; refusing to replace it");
}

void checkOutputs(const std::vector<std::filesystem::path>& outputs, const std::vector<std::filesystem::path>& inputs) {
    std::vector<std::pair<FileIdentity, const std::filesystem::path*>> read;
    for (const auto& in : inputs)
        if (auto id = fileIdentity(in)) read.emplace_back(*id, &in);
    std::vector<std::filesystem::path> names;
    for (const auto& out : outputs) {
        requireReplaceableOutput(out);
        if (auto id = fileIdentity(out))
            for (const auto& [input, name] : read)
                if (*id == input)
                    refuse(out, *name == out ? "is also an input; write the output elsewhere"
                                             : "is the same file as the input " + name->string() +
                                                   "; write the output elsewhere");
        std::error_code ec;
        std::filesystem::path canonical = std::filesystem::weakly_canonical(out, ec);
        if (ec) canonical = std::filesystem::absolute(out).lexically_normal();
        for (const auto& other : names)
            if (other == canonical) refuse(out, "is given as two of the outputs");
        names.push_back(canonical);
    }
}

}  // namespace caustic
