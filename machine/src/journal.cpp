#include "caustic/machine/journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <optional>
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

namespace {

// A whole unsigned decimal (no sign, no blanks), or nothing.
std::optional<std::uint64_t> decimal(std::string_view t) {
    std::uint64_t v = 0;
    if (t.empty() || t.size() > 19) return std::nullopt;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size()) return std::nullopt;
    return v;
}

}  // namespace

JournalState parseJournal(std::string_view text, const std::string& name) {
    constexpr std::string_view kHeader = "caustic-journal 1\n";
    if (text.substr(0, kHeader.size()) != kHeader) throw InputError(name + ": not a caustic journal");
    // Only whole lines count: a torn last line (a power cut mid-write) is dropped.
    text = text.substr(0, text.find_last_of('\n') + 1);
    JournalState s;
    bool have_program = false;
    std::size_t line_no = 1;
    for (std::size_t at = kHeader.size(); at < text.size();) {
        const std::size_t eol = text.find('\n', at);
        const std::string_view line = text.substr(at, eol - at);
        at = eol + 1;
        ++line_no;
        auto bad = [&](const std::string& why) {
            return InputError(name + ": line " + std::to_string(line_no) + ": " + why);
        };
        const std::size_t sp = line.find(' ');
        const std::string_view key = line.substr(0, sp);
        const std::string_view rest = sp == std::string_view::npos ? std::string_view() : line.substr(sp + 1);
        if (key == "program") {
            if (have_program) throw bad("a second program line");
            const std::size_t sp2 = rest.find(' ');
            const std::string_view hex = rest.substr(0, sp2);
            std::uint64_t h = 0;
            const auto r = std::from_chars(hex.data(), hex.data() + hex.size(), h, 16);
            if (hex.size() != 16 || r.ec != std::errc() || r.ptr != hex.data() + hex.size())
                throw bad("the program's hash must be 16 hex digits");
            const std::string_view after = sp2 == std::string_view::npos ? std::string_view() : rest.substr(sp2 + 1);
            const std::optional<std::uint64_t> n = decimal(after.substr(0, after.find(' ')));
            if (!n || *n > kMaxJournalCommands) throw bad("the program's command count is not a count");
            s.program_hash = h;
            s.commands = static_cast<std::size_t>(*n);
            have_program = true;
            continue;
        }
        if (key == "finished" && rest.empty() && sp == std::string_view::npos) {
            if (!have_program) throw bad("'finished' before the program line");
            s.finished = true;
            continue;
        }
        if (key != "done" && key != "sent" && key != "resume") throw bad("not a journal line");
        if (!have_program) throw bad("'" + std::string(key) + "' before the program line");
        const std::optional<std::uint64_t> k = decimal(rest);
        if (!k) throw bad("'" + std::string(key) + "' needs a count");
        if (*k > s.commands)
            throw bad(std::string(key) + " " + std::to_string(*k) + " is past the program's " + std::to_string(s.commands) +
                      " commands");
        const std::size_t v = static_cast<std::size_t>(*k);
        if (key == "done") s.done = std::max(s.done, v);
        else if (key == "sent") s.sent = std::max(s.sent, v);
        else {
            s.resumed_at = v;
            s.sent = 0;  // `sent` is per session
        }
    }
    if (!have_program) throw InputError(name + ": the journal has no program line");
    return s;
}

JournalState readJournal(const std::filesystem::path& path) {
    std::error_code ec;
    const auto st = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(st)) throw InputError(path.string() + ": cannot read the journal (no such file)");
    if (!std::filesystem::is_regular_file(st)) throw InputError(path.string() + ": the journal is not a regular file");
    if (std::filesystem::file_size(path, ec) > (256u << 20)) throw InputError(path.string() + ": too large for a journal");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path.string() + ": cannot read the journal");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return parseJournal(text, path.string());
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
        reopened_ = true;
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

void Journal::flushEvery(double now_s) {
    if (now_s - last_flush_s_ >= flush_interval_s_) {
        flush();
        last_flush_s_ = now_s;
    }
}

void Journal::done(std::size_t done, double now_s) {
    if (done <= last_done_) return;
    last_done_ = done;
    append("done " + std::to_string(done) + "\n");
    flushEvery(now_s);
}

void Journal::sent(std::size_t sent, double now_s) {
    if (sent <= last_sent_) return;
    last_sent_ = sent;
    append("sent " + std::to_string(sent) + "\n");
    flushEvery(now_s);
}

void Journal::resumed(std::size_t at) {
    last_sent_ = 0;
    append("resume " + std::to_string(at) + "\n");
    flush();
}

void Journal::finished() {
    append("finished\n");
    flush();
}

}  // namespace caustic::machine
