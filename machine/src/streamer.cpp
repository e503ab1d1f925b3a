#include "caustic/machine/streamer.h"

#include <algorithm>
#include <cmath>

#include "caustic/core/util/error.h"
#include "caustic/core/util/format.h"
#include "caustic/machine/motion_clock.h"
#include "caustic/postproc/dialect.h"
#include "grbl_streamer.h"
#include "roland_streamer.h"
#include "stream_session.h"

namespace caustic::machine {

using detail::describeCommand;
using postproc::Language;

std::vector<double> commandTimes(const postproc::ParsedProgram& p, const planner::Machine& machine) {
    std::vector<double> t(p.program.commands.size(), 0.0);
    MotionClock clock(machine);
    std::size_t k = 0;
    std::vector<postproc::CanonicalMove> one(1);
    for (const auto& m : p.moves) {
        one[0] = m;
        if (m.command < t.size()) t[m.command] += clock.add(one);
        ++k;
    }
    return t;
}

std::vector<std::string> reentryCommands(const postproc::ParsedProgram& p, std::size_t k,
                                         const planner::Machine& machine, const postproc::ReadOptions& read,
                                         const StreamOptions& o) {
    // The modal state before command k, and the highest the tip has been.
    postproc::ProgramReader reader(p.program.language, read);
    std::vector<postproc::CanonicalMove> scratch;
    double highest_z = -1e300;
    bool moved = false;
    for (std::size_t c = 0; c < k; ++c) {
        scratch.clear();
        reader.execute(p.program.bytes(c), scratch);
        for (const auto& m : scratch) highest_z = std::max({highest_z, m.from_mm.z_mm, m.to_mm.z_mm});
        moved |= !scratch.empty();
    }
    if (k < p.program.commands.size() && !p.program.commands[k].repeatable)
        throw InputError("resume: " + detail::describeCommand(p, k) + " may not be repeated safely; resume elsewhere");
    postproc::ReentryState r;
    r.state = reader.state();
    r.moved = moved;
    r.safe_z_mm = std::max(machine.safe_z_mm, moved ? highest_z : machine.safe_z_mm);
    r.spinup_s = o.spinup_s;
    r.plunge_feed_mm_s = o.plunge_feed_mm_s;
    return postproc::makeDialect(p.program.language, machine)->reentry(r);
}

void validate(const StreamOptions& o) {
    auto seconds = [](double v, const char* flag) {
        if (!(v > 0.0 && v <= 86400.0))
            throw InputError(std::string(flag) + " must be a number of seconds in (0, 86400], got " + general(v));
    };
    seconds(o.poll_interval_s, "--poll-s");
    seconds(o.reply_timeout_s, "--reply-timeout-s");
    seconds(o.stall_timeout_s, "--stall-timeout-s");
    seconds(o.write_timeout_s, "the write timeout");
    if (!(o.spinup_s >= 0.0 && o.spinup_s <= 3600.0))
        throw InputError("the spin-up dwell must be 0..3600 s, got " + general(o.spinup_s));
    if (!(o.plunge_feed_mm_s > 0.0 && std::isfinite(o.plunge_feed_mm_s)))
        throw InputError("the plunge feed must be positive, got " + general(o.plunge_feed_mm_s));
}

void checkSpindleOnWhileCutting(const postproc::ParsedProgram& p) {
    for (const postproc::CanonicalMove& m : p.moves) {
        if (m.motion != postproc::Motion::Feed || m.spindle_on) continue;
        const double lowest_mm = std::min(m.from_mm.z_mm, m.to_mm.z_mm);
        if (lowest_mm < -1e-9) {
            throw InputError("send: " + describeCommand(p, m.command) + " cuts below the stock's top (to z = " +
                             fixed(lowest_mm, 3) + " mm) with the spindle off; nothing was sent");
        }
    }
}

ResumePoint resumePoint(const postproc::ParsedProgram& p, const JournalState& j, std::size_t buffer_bytes) {
    const std::size_t n = p.program.commands.size();
    ResumePoint r;
    r.from = std::min(n, std::max(j.done, j.resumed_at));
    const std::size_t sent = std::min(n, j.sent);
    if (sent <= r.from) return r;
    r.unconfirmed = true;
    auto bytesOf = [&](std::size_t c) {
        return p.program.commands[c].kind == postproc::CommandKind::Comment ? std::size_t{0}
                                                                            : p.program.bytes(c).size();
    };
    // Commands [0, taken) certainly left the mill's buffer (whatever follows them
    // on the wire fills it); the last of them may have been running.
    std::size_t tail = 0, taken = 0;
    for (std::size_t c = sent; c-- > 0;) {
        if (tail >= buffer_bytes) {
            taken = c + 1;
            break;
        }
        tail += bytesOf(c);
    }
    const std::size_t certain = taken > 0 ? taken - 1 : 0;
    if (certain > r.from) r.from = certain;
    for (std::size_t c = r.from; c < sent; ++c)
        if (!p.program.commands[c].repeatable) {
            r.from = 0;
            r.start_over = true;
            break;
        }
    r.repeat_commands = sent - r.from;
    for (std::size_t c = r.from; c < sent; ++c) r.repeat_bytes += bytesOf(c);
    return r;
}

StreamResult streamProgram(const postproc::ParsedProgram& program, Transport& link, const planner::Machine& machine,
                           const postproc::ReadOptions& read, const StreamOptions& options) {
    if (!program.errors.empty()) throw InputError("send: the program has errors: " + program.errors.front().describe());
    validate(options);
    checkSpindleOnWhileCutting(program);
    if (program.program.language == Language::Gcode) return detail::streamGrbl(program, link, machine, read, options);
    return detail::streamRoland(program, link, machine, read, options);
}

}  // namespace caustic::machine
