#include "caustic/machine/grbl_device.h"

#include "caustic/core/util/format.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace caustic::machine {
namespace {

bool has(const std::string& s, std::string_view part) { return s.find(part) != std::string::npos; }

// The line without blanks, comments and terminator, upper case: what grbl keeps of it.
std::string stripped(std::string_view line) {
    std::string out;
    bool paren = false;
    for (char c : line) {
        if (paren) {
            paren = c != ')';
            continue;
        }
        if (c == '(') {
            paren = true;
            continue;
        }
        if (c == ';') break;
        if (c == ' ' || c == '\t' || c == '\r' || c == '\n') continue;
        out.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
    }
    return out;
}

std::string squeezed(std::string_view line) {
    std::string out;
    for (char c : line)
        if (c != ' ' && c != '\t' && c != '\r' && c != '\n') out.push_back(c);
    return out;
}

double length(const postproc::CanonicalMove& m) {
    return std::hypot(m.to_mm.x_mm - m.from_mm.x_mm, m.to_mm.y_mm - m.from_mm.y_mm, m.to_mm.z_mm - m.from_mm.z_mm);
}

planner::Point3 lerp(const planner::Point3& a, const planner::Point3& b, double t) {
    return {a.x_mm + t * (b.x_mm - a.x_mm), a.y_mm + t * (b.y_mm - a.y_mm), a.z_mm + t * (b.z_mm - a.z_mm)};
}

// The point a fraction `f` of the way along `moves` (by length); `cut` gets how
// many moves it reached into (the last partly).
planner::Point3 along(const std::vector<postproc::CanonicalMove>& moves, double f, std::size_t* cut = nullptr) {
    double total = 0.0;
    for (const auto& m : moves) total += length(m);
    double want = std::clamp(f, 0.0, 1.0) * total;
    for (std::size_t k = 0; k < moves.size(); ++k) {
        const double l = length(moves[k]);
        if (want <= l || k + 1 == moves.size()) {
            if (cut) *cut = k + 1;
            return lerp(moves[k].from_mm, moves[k].to_mm, l > 0.0 ? std::min(1.0, want / l) : 1.0);
        }
        want -= l;
    }
    if (cut) *cut = 0;
    return moves.empty() ? planner::Point3{} : moves.back().to_mm;
}

std::string mm(double v) { return fixed(std::abs(v) < 5e-4 ? 0.0 : v, 3); }

}  // namespace

int grblErrorCode(const std::string& m) {
    if (has(m, "without a number") || has(m, "more digits") || has(m, "out of range")) return 2;
    if (has(m, "unexpected character") || has(m, "byte ")) return 1;
    if (has(m, "must be >= 0")) return 4;
    if (has(m, "feed F must be") || has(m, "no feed rate")) return 22;
    if (has(m, "twice in one block")) return 25;
    if (has(m, "two motion commands") || has(m, "two spindle commands")) return 21;
    if (has(m, "line number")) return 27;
    if (has(m, "without P")) return 28;
    if (has(m, "with axis words")) return 31;
    if (has(m, "P without G4")) return 36;
    if (has(m, "system command")) return 3;
    return 20;  // unsupported command: arcs, M4, M6, unknown words, block delete, comments grbl would take
}

std::string grblErrorName(int code) {
    switch (code) {
        case 1:
            return "expected command letter";
        case 2:
            return "bad number format";
        case 3:
            return "invalid '$' statement";
        case 4:
            return "negative value";
        case 9:
            return "G-code locked out during alarm";
        case 11:
            return "line overflow";
        case 20:
            return "unsupported command";
        case 21:
            return "modal group violation";
        case 22:
            return "undefined feed rate";
        case 25:
            return "repeated word";
        case 27:
            return "invalid line number";
        case 28:
            return "value word missing";
        case 31:
            return "axis words where none are used";
        case 36:
            return "unused value words";
        default:
            return "see grbl's error codes";
    }
}

std::string grblAlarmName(int code) {
    switch (code) {
        case 1:
            return "hard limit";
        case 2:
            return "soft limit: a move outside the machine's travel";
        case 3:
            return "reset while in motion: the position may be lost";
        default:
            return "see grbl's alarm codes";
    }
}

GrblDevice::GrblDevice(const planner::Machine& machine, GrblDeviceOptions options, postproc::ReadOptions read)
    : machine_(machine), options_(options), read_(read), clock_(machine), position_mm_(read.start_mm) {
    options_.rx_buffer_bytes = std::max<std::size_t>(1, options_.rx_buffer_bytes);
    options_.planner_blocks = std::max<std::size_t>(1, options_.planner_blocks);
    freshParser(position_mm_);
}

void GrblDevice::freshParser(const planner::Point3& at) {
    postproc::ReadOptions r = read_;
    r.start_mm = at;
    reader_.emplace(postproc::Language::Gcode, r);
    clock_.reset();
}

std::size_t GrblDevice::plannerBlocksUsed() const {
    std::size_t n = 0;
    for (const Block& b : queue_) n += b.moves.size();
    return n;
}

planner::Point3 GrblDevice::positionMm() const {
    if (!running_ || queue_.front().moves.empty()) return position_mm_;
    const double d = run_end_s_ - run_start_s_;
    const double f = held_ ? (d > 0.0 ? 1.0 - held_left_s_ / d : 1.0) : (d > 0.0 ? (now_s_ - run_start_s_) / d : 1.0);
    return along(queue_.front().moves, f);
}

void GrblDevice::answer(const std::string& line) {
    const bool garbage = options_.faults.garbage_after_commands >= 0 && lines_ > options_.faults.garbage_after_commands;
    output_ += garbage ? std::string("#Q!") : line;
    output_ += "\r\n";
}

void GrblDevice::status() {
    const char* state = alarm_ ? "Alarm" : held_ ? "Hold:0" : (!idle() || running_) ? "Run" : "Idle";
    const planner::Point3 p = positionMm();
    double feed = 0.0;
    if (running_ && !held_ && !queue_.front().moves.empty()) {
        const auto& m = queue_.front().moves.front();
        feed = m.motion == postproc::Motion::Rapid ? machine_.rapid_xy_mm_s : m.feed_mm_s;
    }
    const std::size_t used = plannerBlocksUsed();
    char b[256];
    std::snprintf(b, sizeof b, "<%s|MPos:%s,%s,%s|Bf:%zu,%zu|FS:%.0f,%.0f>", state, mm(p.x_mm).c_str(),
                  mm(p.y_mm).c_str(), mm(p.z_mm).c_str(),
                  options_.planner_blocks - std::min(used, options_.planner_blocks),
                  options_.rx_buffer_bytes - rx_.size(), feed * 60.0,
                  reader_->state().spindle_on ? reader_->state().spindle_rpm : 0.0);
    answer(b);
}

bool GrblDevice::stopAll() {
    const bool moving = running_ && !held_ && !queue_.front().moves.empty();
    planner::Point3 at = position_mm_;
    if (running_ && !queue_.front().moves.empty()) {
        // The running block stops where it is: its moves end there.
        const double d = run_end_s_ - run_start_s_;
        const double f =
            held_ ? (d > 0.0 ? 1.0 - held_left_s_ / d : 1.0) : (d > 0.0 ? (now_s_ - run_start_s_) / d : 1.0);
        std::size_t cut = 0;
        at = along(queue_.front().moves, f, &cut);
        if (keep_moves_ && cut > 0) {
            moves_.resize(run_first_move_ + cut);
            moves_.back().to_mm = at;
        }
    }
    if (running_ && !executed_.empty()) executed_.back().end_s = now_s_;
    position_mm_ = at;
    queue_.clear();
    pending_.reset();
    rx_.clear();
    running_ = false;
    held_ = false;
    freshParser(at);  // grbl's gc_init: G0 G54 G17 G21 G90 G94 M5, no feed
    return moving;
}

void GrblDevice::softReset() {
    if (stopAll()) {
        alarm_ = 3;
        output_ += "ALARM:3\r\n";
    }
    output_ += "\r\nGrbl 1.1h ['$' for help]\r\n";
    if (alarm_) output_ += "[MSG:'$H'|'$X' to unlock]\r\n";
}

void GrblDevice::powerCycle() {
    stopAll();
    alarm_ = 0;
    output_ = "\r\nGrbl 1.1h ['$' for help]\r\n";  // what it had to say went with the power
}

void GrblDevice::raiseAlarm(int code) {
    // grbl: a feed hold, then a reset; the position is kept; locked until $X.
    if (running_ && !held_) {
        held_ = true;
        held_left_s_ = std::max(0.0, run_end_s_ - now_s_);
    }
    stopAll();
    alarm_ = code;
    output_ += "ALARM:" + std::to_string(code) + "\r\n[MSG:Reset to continue]\r\n";
}

void GrblDevice::receive(std::string_view bytes) {
    for (char ch : bytes) {
        const auto c = static_cast<unsigned char>(ch);
        if (stalled_) continue;
        if (c == '?') {
            status();
            continue;
        }
        if (c == '!') {
            if (running_ && !held_) {
                held_ = true;
                held_left_s_ = std::max(0.0, run_end_s_ - now_s_);
            }
            continue;
        }
        if (c == '~') {
            if (held_) {
                held_ = false;
                const double d = run_end_s_ - run_start_s_;
                run_start_s_ = now_s_ - (d - held_left_s_);
                run_end_s_ = now_s_ + held_left_s_;
            }
            continue;
        }
        if (c == 0x18) {
            softReset();
            continue;
        }
        if (c >= 0x80) continue;  // grbl 1.1's extended real-time commands: none modelled
        if (rx_.size() >= options_.rx_buffer_bytes) {
            ++overflow_bytes_;
            continue;
        }
        rx_.push_back(ch);
        peak_buffer_bytes_ = std::max(peak_buffer_bytes_, rx_.size());
        if (ch == '\n') work();  // the main loop takes a line as soon as it is complete
    }
    work();
}

void GrblDevice::takeLine(std::string line) {
    const long index = lines_++;
    const std::string code = stripped(line);
    if (code.empty()) {  // blank or comment: ok
        answer("ok");
        return;
    }
    if (code[0] == '$') {
        if (code == "$X") {
            if (alarm_) output_ += "[MSG:Caution: Unlocked]\r\n";
            alarm_ = 0;
            answer("ok");
        } else {
            answer("error:3");
        }
        return;
    }
    if (alarm_) {
        answer("error:9");
        return;
    }
    if (index == options_.faults.error_at_command) {
        answer("error:" + std::to_string(options_.faults.error_code));
        return;
    }
    if (code.size() > options_.line_bytes) {
        answer("error:11");
        return;
    }
    scratch_.clear();
    const postproc::ReadCommand r = reader_->execute(line, scratch_);
    if (!r.ok) {
        answer("error:" + std::to_string(grblErrorCode(r.error.message)));
        return;
    }
    for (const auto& m : scratch_) {
        const planner::Point3& p = m.to_mm;
        const bool outside =
            options_.limits_mm && !options_.limits_mm->empty &&
            (p.x_mm < options_.limits_mm->lo.x_mm - 1e-9 || p.x_mm > options_.limits_mm->hi.x_mm + 1e-9 ||
             p.y_mm < options_.limits_mm->lo.y_mm - 1e-9 || p.y_mm > options_.limits_mm->hi.y_mm + 1e-9 ||
             p.z_mm < options_.limits_mm->lo.z_mm - 1e-9 || p.z_mm > options_.limits_mm->hi.z_mm + 1e-9);
        const bool below = options_.floor_z_mm && p.z_mm < *options_.floor_z_mm - 1e-9;
        if (outside || below) {
            raiseAlarm(2);
            return;
        }
    }
    Block b;
    b.text = squeezed(line);
    b.moves = scratch_;
    b.duration_s = clock_.add(scratch_) + r.dwell_s;
    using K = postproc::CommandKind;
    b.ok_when_done =
        scratch_.empty() && (r.command.kind == K::Spindle || r.command.kind == K::Dwell || r.command.kind == K::End);
    pending_ = std::move(b);
}

bool GrblDevice::pump() {
    bool progress = false;
    for (;;) {
        if (stalled_) return progress;
        if (pending_) {
            if (pending_->ok_when_done) {
                if (!queue_.empty()) break;  // synchronised: waits for the planner to empty
            } else if (!pending_->moves.empty() &&
                       plannerBlocksUsed() + pending_->moves.size() > options_.planner_blocks) {
                break;
            }
            const bool later = pending_->ok_when_done;
            queue_.push_back(std::move(*pending_));
            pending_.reset();
            if (!later) answer("ok");
            startNext();
            progress = true;
            continue;
        }
        const std::size_t nl = rx_.find('\n');
        if (nl == std::string::npos) break;
        if (options_.faults.stall_after_commands >= 0 && lines_ >= options_.faults.stall_after_commands) {
            stalled_ = true;
            return progress;
        }
        std::string line = rx_.substr(0, nl + 1);
        rx_.erase(0, nl + 1);
        takeLine(std::move(line));
        progress = true;
    }
    return progress;
}

void GrblDevice::work() {
    while (pump() | settle()) {}
}

void GrblDevice::startNext() {
    if (running_ || held_ || queue_.empty()) return;
    Block& b = queue_.front();
    running_ = true;
    run_start_s_ = now_s_;
    run_end_s_ = now_s_ + b.duration_s;
    if (!b.text.empty()) executed_.push_back({b.text, run_start_s_, run_end_s_});
    run_first_move_ = moves_.size();
    if (keep_moves_) moves_.insert(moves_.end(), b.moves.begin(), b.moves.end());
}

// Finishes what is due by now (zero-time blocks at once).
bool GrblDevice::settle() {
    bool progress = false;
    while (running_ && !held_ && run_end_s_ <= now_s_) {
        Block& b = queue_.front();
        if (!b.moves.empty()) position_mm_ = b.moves.back().to_mm;
        const bool ok = b.ok_when_done;
        queue_.pop_front();
        running_ = false;
        if (ok) answer("ok");
        startNext();
        progress = true;
    }
    return progress;
}

void GrblDevice::advanceTo(double t_s) {
    while (running_ && !held_ && run_end_s_ <= t_s) {
        now_s_ = std::max(now_s_, run_end_s_);
        work();
    }
    now_s_ = std::max(now_s_, t_s);
}

double GrblDevice::nextEventS() const {
    return running_ && !held_ ? run_end_s_ : std::numeric_limits<double>::infinity();
}

std::string GrblDevice::takeOutput() {
    std::string out;
    out.swap(output_);
    return out;
}

}  // namespace caustic::machine
