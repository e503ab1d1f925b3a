#include "caustic/machine/journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "caustic/core/util/error.h"

namespace caustic::machine {

std::uint64_t programHash(std::string_view bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : bytes) {
        h ^= c;
        h *= 1099511628211ull;
    }
    return h;
}

JournalState readJournal(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path.string() + ": cannot read the journal");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.rfind("caustic-journal 1\n", 0) != 0) throw InputError(path.string() + ": not a caustic journal");
    // Only whole lines count.
    text.erase(text.find_last_of('\n') + 1);
    JournalState s;
    std::istringstream lines(text);
    std::string line;
    bool have_program = false;
    while (std::getline(lines, line)) {
        std::istringstream w(line);
        std::string key;
        w >> key;
        if (key == "program") {
            std::string hex;
            w >> hex >> s.commands;
            s.program_hash = std::stoull(hex, nullptr, 16);
            have_program = true;
        } else if (key == "done") {
            std::size_t k = 0;
            if (w >> k) s.done = std::max(s.done, k);
        } else if (key == "finished") {
            s.finished = true;
        }
    }
    if (!have_program) throw InputError(path.string() + ": the journal has no program line");
    return s;
}

Journal::Journal(const std::filesystem::path& path, std::uint64_t hash, std::size_t commands,
                 const std::string& program_name, double flush_interval_s)
    : path_(path), flush_interval_s_(flush_interval_s) {
    std::error_code ec;
    const bool fresh = !std::filesystem::exists(path, ec) || std::filesystem::file_size(path, ec) == 0;
    if (!fresh) {
        const JournalState s = readJournal(path);
        if (s.program_hash != hash || s.commands != commands)
            throw InputError(path.string() + ": the journal is of another program (or the program changed)");
        last_done_ = s.done;
    }
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(path.string() + ": cannot write the journal (" + std::strerror(errno) + ")");
    if (fresh) {
        char hex[32];
        std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
        append("caustic-journal 1\n");
        append("program " + std::string(hex) + " " + std::to_string(commands) + " " + program_name + "\n");
        flush();
    }
}

Journal::~Journal() {
    if (fd_ < 0) return;
    flush();
    ::close(fd_);
}

void Journal::append(const std::string& line) {
    std::size_t off = 0;
    while (off < line.size()) {
        const ssize_t n = ::write(fd_, line.data() + off, line.size() - off);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw std::runtime_error(path_.string() + ": cannot append to the journal: " + std::strerror(errno));
        }
        off += static_cast<std::size_t>(n);
    }
    dirty_ = true;
}

void Journal::flush() {
    if (fd_ >= 0 && dirty_) ::fdatasync(fd_);
    dirty_ = false;
}

void Journal::done(std::size_t done, double now_s) {
    if (done <= last_done_) return;
    last_done_ = done;
    append("done " + std::to_string(done) + "\n");
    if (now_s - last_flush_s_ >= flush_interval_s_) {
        flush();
        last_flush_s_ = now_s;
    }
}

void Journal::resumed(std::size_t at) {
    append("resume " + std::to_string(at) + "\n");
    flush();
}

void Journal::finished() {
    append("finished\n");
    flush();
}

}  // namespace caustic::machine
