#include "caustic/machine/roland_device.h"

#include <algorithm>
#include <limits>

#include "caustic/planner/removal.h"

namespace caustic::machine {

planner::Heightmap milledStock(const planner::Heightmap& stock, const std::vector<postproc::CanonicalMove>& moves,
                               const planner::Tool& tool) {
    if (moves.empty()) return stock;
    planner::ToolpathPass pass;
    pass.name = "executed";
    pass.moves.reserve(moves.size());
    for (const auto& m : moves)
        pass.moves.push_back(
            {m.motion == postproc::Motion::Rapid ? planner::MoveKind::Rapid : planner::MoveKind::Cut, m.to_mm});
    return planner::removeMaterial(stock, pass, moves.front().from_mm, tool);
}

RolandDevice::RolandDevice(const planner::Machine& machine, RolandDeviceOptions options, postproc::ReadOptions read)
    : options_(options), reader_(postproc::Language::Rml1, read), clock_(machine) {
    options_.stop_free_bytes = std::min(options_.stop_free_bytes, options_.buffer_bytes);
    options_.resume_free_bytes =
        std::clamp(options_.resume_free_bytes, options_.stop_free_bytes, options_.buffer_bytes);
}

void RolandDevice::updateFlow() {
    const std::size_t free = freeBytes();
    if (ready_ && free < options_.stop_free_bytes)
        ready_ = false;
    else if (!ready_ && free >= options_.resume_free_bytes)
        ready_ = true;
}

void RolandDevice::escape(char letter) {
    if (stalled_ || (!options_.answers_queries && letter != 'K')) return;
    if (options_.faults.garbage_after_commands >= 0 && commands_ >= options_.faults.garbage_after_commands &&
        (letter == 'E' || letter == 'B' || letter == 'O')) {
        output_ += "#Q!\r";
        return;
    }
    switch (letter) {
        case 'K':  // abort: the running command finishes; the rest goes
            buffer_.clear();
            halted_ = false;
            clock_.reset();
            updateFlow();
            break;
        case 'E':
            output_ += std::to_string(error_) + "\r";
            error_ = 0;
            break;
        case 'B':
            output_ += std::to_string(freeBytes()) + "\r";
            break;
        case 'O':
            output_ += std::string(idle() && !halted_ ? "8" : "0") + "\r";
            break;
        default:
            error_ = 11;
            break;  // an escape it does not know (RML-1: error 11, unverified)
    }
}

void RolandDevice::receive(std::string_view bytes) {
    bool terminator = false;
    for (char c : bytes) {
        if (c == 0x1b) {  // an escape always starts afresh (after a torn one, say)
            if (escape_state_ != 0) error_ = 11;
            escape_state_ = 1;
            continue;
        }
        if (escape_state_ == 1) {
            escape_state_ = c == '.' ? 2 : 0;
            if (escape_state_ == 0) error_ = 11;
            continue;
        }
        if (escape_state_ == 2) {
            escape_state_ = 0;
            escape(c);
            continue;
        }
        if (c == 0x1b) {
            escape_state_ = 1;
            continue;
        }
        if (buffer_.size() >= options_.buffer_bytes) {
            ++overflow_bytes_;
            error_ = 16;
            continue;
        }
        buffer_.push_back(c);
        terminator |= c == ';';
        peak_buffer_bytes_ = std::max(peak_buffer_bytes_, buffer_.size());
    }
    if (!busy_) startCommands(terminator);
    updateFlow();
}

void RolandDevice::stripBlanks() {
    // Blanks between commands are taken as they come (RML-1 ignores them).
    std::size_t blanks = 0;
    while (blanks < buffer_.size() &&
           (buffer_[blanks] == ' ' || buffer_[blanks] == '\t' || buffer_[blanks] == '\r' || buffer_[blanks] == '\n'))
        ++blanks;
    buffer_.erase(0, blanks);
}

void RolandDevice::startCommands(bool scan) {
    while (!busy_ && !halted_ && !stalled_) {
        stripBlanks();
        if (!scan) break;
        const std::size_t end = postproc::commandEnd(postproc::Language::Rml1, buffer_);
        if (end == std::string_view::npos) break;
        if (options_.faults.stall_after_commands >= 0 && commands_ >= options_.faults.stall_after_commands) {
            stalled_ = true;
            break;
        }
        const std::string text = buffer_.substr(0, end);
        buffer_.erase(0, end);
        stripBlanks();
        scratch_.clear();
        const postproc::ReadCommand r = reader_.execute(text, scratch_);
        const long index = commands_++;
        if (index == options_.faults.error_at_command || !r.ok) {
            error_ = r.ok ? options_.faults.error_code : 1;
            halted_ = true;
            clock_.reset();
            break;
        }
        const double duration = clock_.add(scratch_) + r.dwell_s;
        std::string body(text);
        body.erase(std::remove_if(body.begin(), body.end(),
                                  [](char ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n'; }),
                   body.end());
        if (!body.empty() && body.back() == ';') body.pop_back();
        if (!body.empty()) executed_.push_back({std::move(body), now_s_, now_s_ + duration});
        if (keep_moves_) moves_.insert(moves_.end(), scratch_.begin(), scratch_.end());
        if (duration > 0.0) {
            busy_ = true;
            busy_until_s_ = now_s_ + duration;
        }
    }
    updateFlow();
}

void RolandDevice::advanceTo(double t_s) {
    while (busy_ && busy_until_s_ <= t_s) {
        now_s_ = std::max(now_s_, busy_until_s_);
        busy_ = false;
        startCommands(true);
    }
    now_s_ = std::max(now_s_, t_s);
}

double RolandDevice::nextEventS() const { return busy_ ? busy_until_s_ : std::numeric_limits<double>::infinity(); }

void RolandDevice::powerCycle() {
    // The running command stops where it is (taken as its end: the simulator does
    // not interpolate RML-1 moves); the buffer, the error and the modal state go.
    postproc::ReadOptions r = reader_.options();
    r.start_mm = reader_.state().position_mm;
    reader_ = postproc::ProgramReader(postproc::Language::Rml1, r);
    clock_.reset();
    buffer_.clear();
    output_.clear();
    busy_ = false;
    halted_ = false;
    error_ = 0;
    escape_state_ = 0;
    ready_ = true;
}

std::string RolandDevice::takeOutput() {
    std::string out;
    out.swap(output_);
    return out;
}

}  // namespace caustic::machine
