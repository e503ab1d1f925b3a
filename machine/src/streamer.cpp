#include "caustic/machine/streamer.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "caustic/core/util/error.h"
#include "caustic/machine/motion_clock.h"
#include "grbl_streamer.h"
#include "stream_session.h"

namespace caustic::machine {
namespace {

using postproc::Language;

std::string speed(double mm_s) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", std::max(0.1, std::round(mm_s * 10.0) / 10.0));
    return b;
}

long steps(double mm, const postproc::ReadOptions& read) { return std::lround(mm * read.machine.rml_steps_per_mm); }
long stepsUp(double mm, const postproc::ReadOptions& read) { return static_cast<long>(std::ceil(mm * read.machine.rml_steps_per_mm - 1e-9)); }

using detail::describeCommand;
using detail::formatSeconds;

// One thing to send: a re-entry command or a program command.
struct Item {
    std::string_view bytes;
    long index = -1;  // program command, -1 for re-entry
    std::size_t end = 0;  // cumulative bytes sent at its end
};

}  // namespace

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

std::vector<std::string> reentryCommands(const postproc::ParsedProgram& p, std::size_t k, const planner::Machine& machine,
                                         const postproc::ReadOptions& read, const StreamOptions& o) {
    if (p.program.language == Language::Gcode) return detail::grblReentry(p, k, machine, read, o);
    postproc::ProgramReader reader(Language::Rml1, read);
    std::vector<postproc::CanonicalMove> scratch;
    double highest_z = -1e300;
    for (std::size_t c = 0; c < k; ++c) {
        scratch.clear();
        reader.execute(p.program.bytes(c), scratch);
        for (const auto& m : scratch) highest_z = std::max({highest_z, m.from_mm.z_mm, m.to_mm.z_mm});
    }
    for (std::size_t c = k; c < p.program.commands.size(); ++c)
        if (!p.program.commands[c].repeatable && c == k)
            throw InputError("resume: " + describeCommand(p, c) + " may not be repeated safely; resume elsewhere");
    const postproc::MachineState& s = reader.state();
    const double safe_mm = std::max(machine.safe_z_mm, highest_z > -1e299 ? highest_z : machine.safe_z_mm);
    const long zs = stepsUp(safe_mm, read);
    const long x = steps(s.position_mm.x_mm, read), y = steps(s.position_mm.y_mm, read), z = steps(s.position_mm.z_mm, read);
    const double vz = s.z_speed_mm_s > 0.0 ? s.z_speed_mm_s : machine.rapid_z_mm_s;
    std::vector<std::string> r;
    r.push_back("PA;");
    r.push_back("!VZ" + speed(std::min(vz, machine.rapid_z_mm_s)) + ";");
    r.push_back("!PZ" + std::to_string(zs) + "," + std::to_string(zs) + ";");
    r.push_back("PU;");
    r.push_back("V" + speed(machine.rapid_xy_mm_s) + ";");
    r.push_back("Z" + std::to_string(x) + "," + std::to_string(y) + "," + std::to_string(zs) + ";");
    if (s.spindle_on) {
        r.push_back("!RC" + std::to_string(planner::rmlSpindleCode(machine, s.spindle_rpm)) + ";");
        r.push_back("!MC1;");
        r.push_back("W" + std::to_string(std::lround(o.spinup_s * 1000.0)) + ";");
    }
    r.push_back("V" + speed(std::min(o.plunge_feed_mm_s, s.feed_mm_s > 0.0 ? s.feed_mm_s : o.plunge_feed_mm_s)) + ";");
    r.push_back("Z" + std::to_string(x) + "," + std::to_string(y) + "," + std::to_string(z) + ";");
    if (s.feed_mm_s > 0.0) r.push_back("V" + speed(s.feed_mm_s) + ";");
    if (s.xy_speed_mm_s > 0.0) r.push_back("VS" + speed(s.xy_speed_mm_s) + ";");
    if (s.z_speed_mm_s > 0.0) r.push_back("!VZ" + speed(s.z_speed_mm_s) + ";");
    r.push_back("!PZ" + std::to_string(steps(s.pen_down_z_mm, read)) + "," + std::to_string(steps(s.pen_up_z_mm, read)) + ";");
    if (!s.absolute) r.push_back("PR;");
    if (!s.spindle_on) r.push_back("!MC0;");
    return r;
}

namespace {

class RolandStreamer : public detail::StreamSession {
  public:
    RolandStreamer(const postproc::ParsedProgram& p, Transport& link, const planner::Machine& m,
                   const postproc::ReadOptions& read, const StreamOptions& o)
        : StreamSession(p, link, m, read, o) {}

  private:
    void prepare() override {
        const std::size_t n = p_.program.commands.size();
        if (o_.resume_from > 0) result_.reentry = reentryCommands(p_, o_.resume_from, m_, read_, o_);
        for (const std::string& s : result_.reentry) items_.push_back({s, -1, 0});
        for (std::size_t k = o_.resume_from; k < n; ++k) {
            if (p_.program.commands[k].kind == postproc::CommandKind::Comment) continue;
            items_.push_back({p_.program.bytes(k), static_cast<long>(k), 0});
        }
        std::size_t total = 0;
        for (Item& it : items_) it.end = (total += it.bytes.size());
        planQueue(items_);
    }

    void writeAll(std::string_view bytes, double timeout_s, const std::string& what) {
        const double deadline = now() + timeout_s;
        std::size_t done = 0;
        while (done < bytes.size()) {
            done += link_.write(bytes.substr(done), Millis(50));
            if (done < bytes.size() && now() > deadline)
                throw JobError("the device holds its handshake line down: " + what + " could not be sent in " +
                               std::to_string(static_cast<int>(timeout_s)) + " s");
        }
    }

    // Reads one CR-terminated answer, within the reply timeout.
    std::string answer(const std::string& what) {
        const double deadline = now() + o_.reply_timeout_s;
        for (;;) {
            const auto cr = rx_.find_first_of("\r\n");
            if (cr != std::string::npos) {
                std::string a = rx_.substr(0, cr);
                rx_.erase(0, cr + 1);
                if (a.empty()) continue;
                return a;
            }
            if (now() >= deadline)
                throw JobError("the device does not answer: no reply to " + what + " within " +
                               formatSeconds(o_.reply_timeout_s) + " s; " + confirmedText());
            char buf[256];
            const std::size_t got = link_.read(buf, sizeof buf, Millis(20));
            rx_.append(buf, got);
        }
    }

    long number(const std::string& a, const std::string& what) {
        char* end = nullptr;
        const long v = std::strtol(a.c_str(), &end, 10);
        if (a.empty() || *end != '\0' || a.size() > 9) {
            std::string shown;
            for (char c : a.substr(0, 32)) shown += (c >= 32 && c < 127) ? c : '?';
            throw JobError("garbage from the device: '" + shown + "' in answer to " + what + " (expected a number); " +
                           std::to_string(result_.done) + " commands confirmed");
        }
        return v;
    }

    // Waits for the device to be idle and learns its buffer's size.
    void handshake() override {
        // ESC.K first: whatever the device still holds from an earlier session (a half-received
        // command after a pulled cable, commands past the journal) goes; the running one finishes.
        writeAll("\x1b.K", o_.write_timeout_s, "ESC.K");
        const double deadline = now() + o_.stall_timeout_s + 60.0;
        for (;;) {
            writeAll("\x1b.O", o_.write_timeout_s, "ESC.O");
            if (number(answer("ESC.O"), "ESC.O") == 8) break;
            if (now() > deadline) throw JobError("the device stays busy: it never became idle before the job");
            link_.sleep(Millis(100));
        }
        writeAll("\x1b.E", o_.write_timeout_s, "ESC.E");
        const long e = number(answer("ESC.E"), "ESC.E");
        if (e != 0) spdlog::warn("{}: the device had error {} from before this job (cleared)", link_.name(), e);
        writeAll("\x1b.B", o_.write_timeout_s, "ESC.B");
        buffer_size_ = number(answer("ESC.B"), "ESC.B");
        if (buffer_size_ <= 0) throw JobError("the device reports a receive buffer of " + std::to_string(buffer_size_) + " bytes");
        spdlog::debug("{}: idle, receive buffer {} bytes", link_.name(), buffer_size_);
    }

    // ESC.O, ESC.E, ESC.B in one go; their answers update what is confirmed.
    void poll() {
        const std::size_t sent_at = sent_;
        writeAll("\x1b.O\x1b.E\x1b.B", o_.write_timeout_s, "a status query");
        const bool idle = number(answer("ESC.O"), "ESC.O") == 8;
        const long error = number(answer("ESC.E"), "ESC.E");
        const long free = number(answer("ESC.B"), "ESC.B");
        if (free < 0 || free > buffer_size_) throw JobError("garbage from the device: ESC.B says " + std::to_string(free) +
                                                            " bytes free of " + std::to_string(buffer_size_));
        const std::size_t consumed = sent_at - std::min<std::size_t>(sent_at, static_cast<std::size_t>(buffer_size_ - free));
        // Items started: those that end within the consumed bytes.
        // (The ends grow along the items: a binary search, not a scan from the first
        // item at every poll, which made a dry run of the paper's 830 k commands quadratic.)
        const std::size_t started = static_cast<std::size_t>(
            std::partition_point(items_.begin(), items_.end(), [&](const Item& it) { return it.end <= consumed; }) -
            items_.begin());
        if (error != 0) {
            const std::size_t failed = started == 0 ? 0 : started - 1;
            const std::string what = items_.empty() ? std::string("a command")
                                     : items_[failed].index >= 0 ? describeCommand(p_, static_cast<std::size_t>(items_[failed].index))
                                                                : "re-entry command '" + std::string(items_[failed].bytes) + "'";
            confirm(failed);
            safeStop();
            throw JobError("the device reported error " + std::to_string(error) + " (" + errorName(error) + ") at " + what +
                           "; the job is stopped, the tool raised and the spindle off");
        }
        std::size_t completed = idle && consumed == sent_at ? started : (started == 0 ? 0 : started - 1);
        spdlog::trace("poll at {:.3f} s: idle {}, free {}, sent {}, consumed {}, started {}, completed {}", now(), idle, free,
                      sent_at, consumed, started, completed);
        if (completed > confirmed_items_) {
            confirmed_items_ = completed;
            last_progress_s_ = now();
        }
        confirm(confirmed_items_);
        idle_ = idle && consumed == sent_at;
    }

    static std::string errorName(long e) {
        switch (e) {
            case 1: return "a command it does not understand";
            case 2: return "wrong number of parameters";
            case 3: return "a parameter out of range";
            case 13: return "a parameter out of range";
            case 15: return "framing, parity or overrun: check baud and settings";
            case 16: return "buffer overflow: the handshake does not match";
            default: return "see the machine's manual";
        }
    }

    // Records that items [0, items) completed.
    void confirm(std::size_t items) {
        std::size_t done = result_.done;
        // The program's items come in command order after the re-entry items (index -1):
        // the last program item among the first `items` has the largest index.
        for (std::size_t k = std::min(items, items_.size()); k > 0; --k)
            if (items_[k - 1].index >= 0) {
                done = std::max(done, static_cast<std::size_t>(items_[k - 1].index) + 1);
                break;
            }
        result_.done = done;
        if (o_.journal) o_.journal->done(done, now());
    }

    void safeStop() {
        try {
            writeAll("\x1b.K", 30.0, "ESC.K");
            const long zs = stepsUp(m_.safe_z_mm, read_);
            const std::string raise = "!PZ" + std::to_string(zs) + "," + std::to_string(zs) + ";PU;!MC0;";
            writeAll(raise, 30.0, "the raise");
            const double deadline = now() + 120.0;
            for (;;) {
                writeAll("\x1b.O", 10.0, "ESC.O");
                if (number(answer("ESC.O"), "ESC.O") == 8 || now() > deadline) break;
                link_.sleep(Millis(100));
            }
        } catch (const std::exception& e) {
            spdlog::error("{}: could not stop the machine safely: {}", link_.name(), e.what());
        }
    }

    void loop() override {
        std::size_t next = 0, offset = 0;
        double last_poll = -1e300, last_report = -1e300;
        last_progress_s_ = now();
        bool paused = false;
        for (;;) {
            const int control = o_.control ? o_.control->load() : 0;
            if (control == static_cast<int>(StreamControl::abort)) {
                if (offset != 0) {  // finish the half-sent command first: a command boundary
                    sent_ += link_.write(items_[next].bytes.substr(offset), Millis(1000));
                    continue;
                }
                poll();
                safeStop();
                throw JobError("aborted by the operator after " + std::to_string(result_.done) +
                               " commands; the tool is raised and the spindle off");
            }
            paused = control == static_cast<int>(StreamControl::pause) && offset == 0;
            bool wrote = false;
            if (!paused && next < items_.size()) {
                const std::size_t w = link_.write(items_[next].bytes.substr(offset), Millis(10));
                offset += w;
                sent_ += w;
                result_.bytes_sent += w;
                wrote = w > 0;
                if (offset == items_[next].bytes.size()) {
                    ++next;
                    offset = 0;
                }
            }
            const bool all_sent = next == items_.size();
            // Queries go between any two bytes: the device takes escapes on arrival.
            if (now() - last_poll >= o_.poll_interval_s) {
                poll();
                last_poll = now();
                if (all_sent && idle_ && confirmed_items_ == items_.size()) break;
            } else if (!wrote) {
                link_.sleep(Millis(std::max<long>(1, std::min<long>(20, std::lround(1000.0 * (o_.poll_interval_s - (now() - last_poll)))))));
            }
            // Progress: what the device holds may take its estimated time, plus the stall allowance.
            if (!paused && confirmed_items_ < items_.size()) {
                const double allowed = allowedStallS(confirmed_items_, next);
                if (stalled(allowed)) throw JobError(stalledText("command completed", allowed));
            } else {
                last_progress_s_ = now();
            }
            reportEvery(last_report, paused);
        }
        report(false);
    }

    std::vector<Item> items_;
    std::string rx_;
    std::size_t sent_ = 0;
    long buffer_size_ = 0;
    std::size_t confirmed_items_ = 0;
    bool idle_ = false;
};

}  // namespace

StreamResult streamProgram(const postproc::ParsedProgram& program, Transport& link, const planner::Machine& machine,
                           const postproc::ReadOptions& read, const StreamOptions& options) {
    if (!program.errors.empty()) throw InputError("send: the program has errors: " + program.errors.front().describe());
    if (program.program.language == Language::Gcode) return detail::streamGrbl(program, link, machine, read, options);
    RolandStreamer s(program, link, machine, read, options);
    return s.run();
}

}  // namespace caustic::machine
