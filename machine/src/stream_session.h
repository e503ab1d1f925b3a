#pragma once
// What the two streamers (RML-1 in roland_streamer.cpp, grbl in grbl_streamer.cpp)
// share about a job; internal. Each dialect says how to talk to its device
// (prepare, handshake, loop); the session keeps the rest: the resume check, the
// time model and the ETA, the journal's start and end, the progress report, and
// the words for how far the job got when it stops.

#include <cstdio>
#include <string>
#include <vector>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/machine/streamer.h"

namespace caustic::machine::detail {

// "command 12 (line 14: 'PD100,200;')"; "the end of the program" past the end.
std::string describeCommand(const postproc::ParsedProgram& program, std::size_t k);

class StreamSession {
  public:
    virtual ~StreamSession() = default;

    // Streams the whole job: throws InputError for a resume point past the end
    // of the program, JobError (with what is confirmed) when the link fails or
    // the device stops the job.
    StreamResult run();

  protected:
    StreamSession(const postproc::ParsedProgram& p, Transport& link, const planner::Machine& m,
                  const postproc::ReadOptions& read, const StreamOptions& o);

    // Builds what is to be sent (re-entry commands first, then the program from
    // o_.resume_from), and fills queue_s_ through planQueue().
    virtual void prepare() = 0;
    // Brings the device to a known, idle state before the first byte of the job.
    virtual void handshake() = 0;
    // Sends everything and returns when the device has confirmed it all.
    virtual void loop() = 0;

    double now() const { return link_.nowS(); }

    // queue_s_[i]: the estimated time of items [0, i); re-entry items (index < 0)
    // get a generous minute each.
    template <class Items>
    void planQueue(const Items& items) {
        queue_s_.assign(items.size() + 1, 0.0);
        for (std::size_t i = 0; i < items.size(); ++i)
            queue_s_[i + 1] =
                queue_s_[i] + (items[i].index >= 0 ? times_[static_cast<std::size_t>(items[i].index)] : 60.0);
    }

    // "N commands confirmed (up to command ...)"; unconfirmed: "N commands sent (up to ...), none confirmed ...".
    std::string confirmedText() const;
    // Calls the progress callback with what is confirmed, the time and the ETA.
    void report(bool paused);
    // The same, at most every 0.2 s.
    void reportEvery(double& last_report_s, bool paused);

    // How long the device may go without progress while it holds items
    // [from, sent): their estimated time, half again, plus the stall timeout.
    double allowedStallS(std::size_t from, std::size_t sent) const;
    // Whether it has gone longer than that since last_progress_s_.
    bool stalled(double allowed_s) const { return now() - last_progress_s_ > allowed_s; }
    // "the device stalled: no <what> for N s (the time model allows M s); N commands confirmed ...".
    std::string stalledText(const std::string& what, double allowed_s) const;

    const postproc::ParsedProgram& p_;
    Transport& link_;
    const planner::Machine& m_;
    const postproc::ReadOptions& read_;
    const StreamOptions& o_;
    std::vector<double> times_;     // estimated time of each command
    std::vector<double> suffix_s_;  // estimated time of commands [k, n)
    std::vector<double> queue_s_;   // see planQueue()
    StreamResult result_;
    double start_s_ = 0.0;
    double last_progress_s_ = 0.0;  // when the device last took or finished something
    // A mill that answers no status queries: progress is what was sent.
    bool unconfirmed_ = false;
    std::size_t sent_done_ = 0;  // program commands [0, sent_done_) on the wire
};

}  // namespace caustic::machine::detail
