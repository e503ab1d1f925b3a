#pragma once
// The job's journal: an append-only text file of what the device has
// confirmed, so that a job can be resumed after a crash, a pulled cable or a
// power cut. It is flushed (fdatasync) at most `flush_interval_s` after a
// change, and at the end. Lines:
//   caustic-journal 1
//   program <fnv-1a 64 of the program's bytes, hex> <commands> <path>
//   done <k>          commands [0, k) completed on the device
//   sent <k>          commands [0, k) went out on the link, unconfirmed (a mill
//                     that answers no status queries: resume backs off from it)
//   resume <k>        a resumed session began at command k
//   finished          every command completed
// A torn last line (a power cut mid-write) is ignored when reading; any other
// line that is not one of these, or a count past the program's, is refused.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace caustic::machine {

std::uint64_t programHash(std::string_view bytes);

// The largest command count a journal may name (a program of more is not one we wrote).
inline constexpr std::uint64_t kMaxJournalCommands = 1ull << 40;

struct JournalState {
    std::uint64_t program_hash = 0;
    std::size_t commands = 0;
    std::size_t done = 0;        // the largest `done` recorded: confirmed by the device
    std::size_t resumed_at = 0;  // the last session's `resume` (0: the first session)
    std::size_t sent = 0;        // the largest `sent` since that `resume` (0: none)
    bool finished = false;
};

// Parses a journal's text; throws InputError naming `name` (and the line) when
// it is not a journal, a line is malformed or a number is out of range.
JournalState parseJournal(std::string_view text, const std::string& name);
// Reads a journal file (at most 256 MB); throws InputError naming the file when
// it is missing, not a regular file, or not a journal.
JournalState readJournal(const std::filesystem::path& path);

class Journal {
  public:
    // Opens for appending; writes the header if the file is new or empty.
    // Throws InputError naming the file if it cannot, or if an existing
    // journal belongs to another program.
    Journal(const std::filesystem::path& path, std::uint64_t program_hash, std::size_t commands,
            const std::string& program_name, double flush_interval_s = 1.0);
    ~Journal();
    Journal(const Journal&) = delete;
    Journal& operator=(const Journal&) = delete;

    // Records that commands [0, done) completed; `now_s` on any clock, for the flush interval.
    void done(std::size_t done, double now_s);
    // Records that commands [0, sent) went out, unconfirmed (same flushing).
    void sent(std::size_t sent, double now_s);
    void resumed(std::size_t at);
    // Whether the file held a journal before (a later session of the job).
    bool reopened() const { return reopened_; }
    void finished();
    void flush();

  private:
    void append(const std::string& line);
    void flushEvery(double now_s);

    int fd_ = -1;
    std::filesystem::path path_;
    double flush_interval_s_;
    double last_flush_s_ = -1e300;
    bool dirty_ = false;
    std::size_t last_done_ = 0;
    std::size_t last_sent_ = 0;
    bool reopened_ = false;
};

}  // namespace caustic::machine
