#pragma once
// The streamer: sends a Program to a mill over a Transport. RML-1 (Roland):
// the handshake line (or XON/XOFF) keeps the device's buffer from overflowing;
// every `poll_interval_s` it asks ESC.O, ESC.E, ESC.B, which tell what the
// device has taken from its buffer, whether it is idle and whether it failed;
// a command counts as completed once the device has started the one after it
// (or is idle). Completed commands go to the journal.
//
// Resume (`resume_from` = the journal's done count k > 0): the modal state
// before command k is rebuilt from the program with postproc's reader, and
// these re-entry commands go first, as postproc/dialect.h spells them (RML-1):
//   PA;  !VZ v;  !PZ s,s;  PU;        raise where the tool is, to safe height s
//   V r;  Z x,y,s;                    across at safe height, above command k's start
//   !RC c;  !MC1;  W ms;              the spindle as it was (if it was on)
//   V p;  Z x,y,z;                    down to command k's start at the plunge speed
//   V f;  VS f;  !VZ v;  !PZ d,u;     the speeds and pen heights as they were
// then command k and the rest. Commands the device completed after the
// journal's last flush run again: the journal never runs ahead of the device,
// so nothing is skipped, and a re-run command is an absolute move along the
// same path (postproc marks which are repeatable; resuming refuses otherwise).
//
// G-code (grbl): the session starts with status queries ('?') until the device
// is idle (it may still be running what an earlier session sent), then a soft
// reset (0x18: a half-sent line from before goes; the banner comes back);
// a device in alarm is refused. Lines go in send-response or char-count mode
// (GrblMode); `ok` means a line is in the device's planner, not that it ran:
// a command is confirmed (journal) once the '?' report's free planner blocks
// show it has left the planner, or the device is idle with every line answered.
// `error:N` and `ALARM:N` stop the job (naming the command and its line), as
// do a stall, garbage and an unexpected banner (the device reset: a power
// cut). Re-entry on resume (grbl):
//   G21 G90 G94 G17;  G0 Z s;  G0 X x Y y;    up where the tool is, across at safe height
//   S rpm M3;  G4 P spinup                     the spindle as it was (if it was on)
//   G1 Z z F plunge;  F feed;  [G0]  [G91] [G20 F]  the modal state as it was
// Abort (G-code): '!' (feed hold), 0x18 (soft reset: buffer and planner go),
// "$X", "G21 G90", "G0 Z safe", "M5".
//
// A mill that answers no status queries (RML-1; the simplest senders in use
// stream on the handshake alone, and which escapes the EGX-600 answers is
// unverified): when the handshake's first ESC.O goes unanswered for
// reply_timeout_s, the streamer says so once ("the mill does not answer status
// queries: progress is what was sent, not what ran") and streams on flow
// control alone (refused without flow control: nothing would pace it). Progress
// and the journal (`sent k`) are then what went out on the wire; the ESC.O probe
// is repeated now and then between commands, and once answers come they are used
// again. A stall is a handshake held off longer than the time model allows for
// what the mill may hold (rml_buffer_bytes, from the machine file). At the end
// the streamer waits the time model's estimate of that tail. See resumePoint for
// where such a job resumes.
//
// Without flow control (StreamOptions::flow_control false) a mill that answers
// is paced on the free space ESC.B reports: no more than that goes out before the
// next answer.
//
// Before a byte is sent the program is checked: a cutting move (a feed below the
// work frame's z = 0, the stock's top face) with the spindle off is refused.
//
// Abort (StreamControl::abort, e.g. Ctrl-C): ESC.K (the device finishes its
// current command and discards its buffer), then "!PZ s,s;PU;" (the tool
// raised where it is) and "!MC0;" (spindle off). A device error (ESC.E non-zero),
// a stall (no answer, or no progress for longer than the time model allows),
// garbage answers or a lost link stop the job with a JobError naming the
// command and its line; where the link still works the abort sequence runs first.

#include <atomic>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "caustic/machine/journal.h"
#include "caustic/machine/transport.h"
#include "caustic/planner/machine.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::machine {

// A job that stopped: the device reported an error, stalled, the link went
// away, or the operator aborted. The message names the command and its line.
class JobError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

enum class StreamControl : int { run = 0, pause = 1, abort = 2 };

// How a G-code (grbl) program is streamed (see grbl_streamer below).
enum class GrblMode {
    char_count,     // lines in flight while their bytes fit the device's receive buffer (grbl's fast mode)
    send_response,  // one line, then wait for its ok or error (grbl's recommended mode)
};
GrblMode parseGrblMode(const std::string& text, const std::string& flag = "--grbl-mode");
std::string toString(GrblMode mode);

struct StreamProgress {
    std::size_t done = 0;  // commands completed
    std::size_t total = 0;
    double elapsed_s = 0.0;  // on the link's clock
    double eta_s = 0.0;      // the time model's estimate of what is left
    bool paused = false;
};

struct StreamOptions {
    double poll_interval_s = 0.25;  // status queries (s, link clock)
    double reply_timeout_s = 5.0;   // an unanswered query means a stalled device (s)
    double stall_timeout_s = 10.0;  // no command completes for this long past its estimated time (s)
    double write_timeout_s = 60.0;  // the handshake holds a byte back this long past the estimate: stalled (s)
    double spinup_s = 2.0;          // dwell after the spindle starts on resume (s)
    double plunge_feed_mm_s = 1.0;  // the re-entry's way down (mm/s)
    std::size_t resume_from = 0;    // first command to send; > 0: a resume (the re-entry goes first)
    bool flow_control = true;       // the link holds bytes back for the device (RTS/CTS, DTR/DSR, XON/XOFF)
    GrblMode grbl_mode = GrblMode::char_count;  // G-code programs only
    std::size_t grbl_rx_bytes = 128;            // the grbl device's receive buffer (bytes), for char_count
    Journal* journal = nullptr;
    std::atomic<int>* control = nullptr;  // StreamControl, set from another thread or a signal handler
    std::function<void(const StreamProgress&)> progress;
};

struct StreamResult {
    std::size_t done = 0;    // program commands completed
    double elapsed_s = 0.0;  // on the link's clock
    std::size_t bytes_sent = 0;
    std::vector<std::string> reentry;  // the re-entry commands sent before resume_from
};

// Throws InputError naming the flag for a poll interval, reply or stall timeout
// that is not a positive finite number of seconds.
void validate(const StreamOptions& options);

// Where to resume `program` from its journal. Confirmed (`done`) commands and a
// resumed session's start are certain. A session that could not confirm (`sent`)
// is backed off: the mill may still have held up to `buffer_bytes` of what went
// out (a power cut loses them) and may have been running the command before
// those, so the resume starts before both. If a command that may run again is
// not repeatable (postproc marks them), the job starts over from command 0.
struct ResumePoint {
    std::size_t from = 0;             // first command to send
    bool unconfirmed = false;         // backed off from `sent`
    bool start_over = false;          // a non-repeatable command was in the range that may repeat
    std::size_t repeat_commands = 0;  // at most this many commands run twice: [from, sent)
    std::size_t repeat_bytes = 0;     // their bytes
};
ResumePoint resumePoint(const postproc::ParsedProgram& program, const JournalState& journal, std::size_t buffer_bytes);

// Throws InputError naming the command and its line for a cutting move (a feed
// move reaching below z = 0, the stock's top face in the work frame) with the
// spindle off: a program must never push a still cutter into the stock.
void checkSpindleOnWhileCutting(const postproc::ParsedProgram& program);

// The re-entry commands for resuming `program` at command k (see above).
std::vector<std::string> reentryCommands(const postproc::ParsedProgram& program, std::size_t k,
                                         const planner::Machine& machine, const postproc::ReadOptions& read,
                                         const StreamOptions& options);

// Per-command estimated times (s) from the machine file's motion model.
std::vector<double> commandTimes(const postproc::ParsedProgram& program, const planner::Machine& machine);

// Streams; returns when every command completed. Throws JobError (see above).
StreamResult streamProgram(const postproc::ParsedProgram& program, Transport& link, const planner::Machine& machine,
                           const postproc::ReadOptions& read, const StreamOptions& options);

}  // namespace caustic::machine
