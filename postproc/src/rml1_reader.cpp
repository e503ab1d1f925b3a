// The RML-1 parser (see program_reader.h for what it understands).

#include <cmath>
#include <vector>

#include "caustic/postproc/dialect.h"
#include "caustic/postproc/program_reader.h"
#include "reader_support.h"

namespace caustic::postproc {
namespace {

using detail::isBlank;

struct Parameter {
    double value = 0.0;
    bool integer = true;
    std::size_t at = 0;  // index in the command
};

// A command's name and parameters, or the first error in it.
struct Tokens {
    std::string name;
    std::size_t name_at = 0;
    std::vector<Parameter> params;
    bool ok = true;
    std::size_t error_at = 0;
    std::string error;
};

// Fills `t` (reused from command to command, so that its vector keeps its memory).
void tokenize(std::string_view s, Tokens& t) {
    t.name.clear();
    t.name_at = 0;
    t.params.clear();
    t.ok = true;
    t.error_at = 0;
    t.error.clear();
    auto fail = [&](std::size_t at, std::string message) {
        t.ok = false;
        t.error_at = at;
        t.error = std::move(message);
    };
    std::size_t i = 0;
    while (i < s.size() && isBlank(s[i])) ++i;
    t.name_at = i;
    if (i < s.size() && (s[i] == '!' || s[i] == '^')) t.name += s[i++];
    while (i < s.size() && s[i] >= 'A' && s[i] <= 'Z') t.name += s[i++];
    if (i < s.size() && !isBlank(s[i]) && !(s[i] >= '0' && s[i] <= '9') && s[i] != '-' && s[i] != '+' && s[i] != '.' &&
        s[i] != ';') {
        const char c = s[i];
        if (c >= 'a' && c <= 'z')
            return fail(i, std::string("lower-case '") + c + "' in a command name (RML-1 is upper case)");
        return fail(i, std::string("unexpected character '") + c + "'");
    }
    if (t.name.empty() || t.name == "!" || t.name == "^") {
        while (i < s.size() && isBlank(s[i])) ++i;
        if (i < s.size() && s[i] != ';') return fail(i, "expected a command name");
    }
    bool expect_value = false;  // after a ','
    while (true) {
        while (i < s.size() && isBlank(s[i])) ++i;
        if (i >= s.size() || s[i] == ';') break;
        if (!t.params.empty() && !expect_value) {
            if (s[i] != ',') return fail(i, std::string("expected ',' or ';', found '") + s[i] + "'");
            ++i;
            expect_value = true;
            continue;
        }
        const detail::Number n = detail::readNumber(s, i);
        if (n.length == 0) return fail(i, std::string("expected a number, found '") + s[i] + "'");
        if (n.too_long) return fail(i, "number with more digits than a double holds exactly");
        t.params.push_back({n.value, n.integer, i});
        i += n.length;
        expect_value = false;
    }
    if (expect_value) return fail(i, "a parameter is missing after ','");
    if (i < s.size() && s[i] == ';') {
        ++i;
        while (i < s.size() && isBlank(s[i])) ++i;
        if (i < s.size()) return fail(i, "more than one command (text after ';')");
    }
}

}  // namespace

ReadCommand ProgramReader::executeRml1(std::string_view s, std::vector<CanonicalMove>& moves, SourceLocation at) {
    ReadCommand r;
    r.command.kind = CommandKind::Setup;
    std::size_t first = 0;
    while (first < s.size() && isBlank(s[first])) ++first;
    r.at = detail::advance(at, s, first);
    auto fail = [&](std::size_t k, std::string message) {
        r.ok = false;
        r.error = {detail::advance(at, s, k), std::move(message)};
        return r;
    };
    if (const std::size_t bad = detail::firstBadByte(s); bad != std::string_view::npos) {
        const auto c = static_cast<unsigned char>(s[bad]);
        if (c == 0x1b) return fail(bad, "device-control escape (ESC) inside a program");
        return fail(bad, (c >= 0x80 ? "non-ASCII byte " : "control byte ") + detail::byteName(c));
    }
    thread_local Tokens t;
    tokenize(s, t);
    if (!t.ok) return fail(t.error_at, t.error);
    const std::string& name = t.name;
    const std::vector<Parameter>& p = t.params;
    const planner::Machine& machine = options_.machine;
    const double step = 1.0 / static_cast<double>(machine.rml_steps_per_mm);

    auto needCount = [&](std::size_t lo, std::size_t hi) -> bool { return p.size() >= lo && p.size() <= hi; };
    auto countError = [&](const std::string& what) { return fail(t.name_at, name + " takes " + what); };
    // A coordinate parameter: an integer in the range, in steps; returns mm.
    std::size_t bad_param = std::string::npos;
    std::string bad_message;
    auto coordinate = [&](std::size_t k) -> double {
        const Parameter& q = p[k];
        if (bad_param != std::string::npos) return 0.0;
        if (!q.integer) {
            bad_param = q.at;
            bad_message = "coordinate " + std::to_string(q.value) + " is not an integer number of steps";
        } else if (q.value < static_cast<double>(static_cast<std::int64_t>(machine.rml_min)) ||
                   q.value > static_cast<double>(static_cast<std::int64_t>(machine.rml_max))) {
            bad_param = q.at;
            bad_message = "coordinate " + std::to_string(static_cast<long long>(q.value)) +
                          " is outside the parameter range [" +
                          std::to_string(static_cast<std::int64_t>(machine.rml_min)) + ", " +
                          std::to_string(static_cast<std::int64_t>(machine.rml_max)) + "]";
        }
        return q.value * step;
    };
    auto speed = [&](std::size_t k, double& into) -> bool {
        const Parameter& q = p[k];
        if (!(q.value > 0.0) || q.value > 1000.0) {
            bad_param = q.at;
            bad_message = "speed " + std::to_string(q.value) + " mm/s is outside (0, 1000]";
            return false;
        }
        into = q.value;
        return true;
    };
    auto addMove = [&](const planner::Point3& to, double feed) {
        CanonicalMove m;
        m.from_mm = state_.position_mm;
        m.to_mm = to;
        m.motion = Motion::Feed;
        m.feed_mm_s = feed;
        m.spindle_on = state_.spindle_on;
        m.spindle_rpm = state_.spindle_rpm;
        m.command = commands_;
        moves.push_back(m);
        state_.position_mm = to;
    };
    auto target = [&](double x, double y, double z) {
        if (state_.absolute) return planner::Point3{x, y, z};
        return planner::Point3{state_.position_mm.x_mm + x, state_.position_mm.y_mm + y, state_.position_mm.z_mm + z};
    };
    // PU / PD: to the pen height (a vertical move at !VZ), then to each x,y pair at VS.
    auto penMoves = [&](bool down) {
        const double z = down ? state_.pen_down_z_mm : state_.pen_up_z_mm;
        state_.pen_down = down;
        if (state_.position_mm.z_mm != z)
            addMove({state_.position_mm.x_mm, state_.position_mm.y_mm, z}, state_.z_speed_mm_s);
        for (std::size_t k = 0; k + 1 < p.size(); k += 2) {
            const double x = coordinate(k), y = coordinate(k + 1);
            planner::Point3 to = target(x, y, 0.0);
            to.z_mm = z;
            addMove(to, state_.xy_speed_mm_s);
        }
    };

    if (name.empty()) {  // ";;": an empty command does nothing
        r.command.kind = CommandKind::Setup;
        if (!p.empty()) return fail(first, "parameters without a command name");
        return r;
    }
    if (name == "Z") {
        if (p.empty() || p.size() % 3 != 0) return countError("x,y,z triples");
        const planner::Point3 start = state_.position_mm;
        for (std::size_t k = 0; k + 2 < p.size(); k += 3) {
            const double x = coordinate(k), y = coordinate(k + 1), z = coordinate(k + 2);
            addMove(target(x, y, z), state_.feed_mm_s);
        }
        const planner::Point3 end = state_.position_mm;
        r.command.kind = (end.x_mm == start.x_mm && end.y_mm == start.y_mm && end.z_mm < start.z_mm)
                             ? CommandKind::Plunge
                             : CommandKind::Cut;
        r.command.repeatable = state_.absolute;
    } else if (name == "PU" || name == "PD") {
        if (p.size() % 2 != 0) return countError("x,y pairs");
        penMoves(name == "PD");
        r.command.kind = name == "PU" ? CommandKind::Rapid : CommandKind::Cut;
        r.command.repeatable = state_.absolute || p.empty();
    } else if (name == "PA" || name == "PR") {
        if (p.size() % 2 != 0) return countError("x,y pairs");
        state_.absolute = name == "PA";
        if (p.empty()) {
            r.command.kind = CommandKind::Setup;
        } else {
            penMoves(state_.pen_down);
            r.command.kind = state_.pen_down ? CommandKind::Cut : CommandKind::Rapid;
            r.command.repeatable = state_.absolute;
        }
    } else if (name == "V" || name == "VS" || name == "!VZ") {
        if (!needCount(1, 1)) return countError("one speed (mm/s)");
        double& into = name == "V" ? state_.feed_mm_s : name == "VS" ? state_.xy_speed_mm_s : state_.z_speed_mm_s;
        speed(0, into);
        r.command.kind = CommandKind::Speed;
    } else if (name == "!PZ") {
        if (!needCount(1, 2)) return countError("z1[,z2] in steps");
        state_.pen_down_z_mm = coordinate(0);
        if (p.size() == 2) state_.pen_up_z_mm = coordinate(1);
        r.command.kind = CommandKind::Setup;
    } else if (name == "!MC") {
        if (!needCount(1, 1) || !p[0].integer || (p[0].value != 0.0 && p[0].value != 1.0))
            return fail(p.empty() ? t.name_at : p[0].at, "!MC takes 0 (spindle off) or 1 (spindle on)");
        state_.spindle_on = p[0].value == 1.0;
        r.command.kind = CommandKind::Spindle;
    } else if (name == "!RC") {
        if (!needCount(1, 1) || !p[0].integer || p[0].value < machine.rml_rc_min || p[0].value > machine.rml_rc_max)
            return fail(p.empty() ? t.name_at : p[0].at, "!RC takes a spindle speed code " +
                                                             std::to_string(machine.rml_rc_min) + ".." +
                                                             std::to_string(machine.rml_rc_max));
        state_.spindle_rpm = rpmFromRmlSpindleCode(machine, static_cast<int>(p[0].value));
        r.command.kind = CommandKind::Spindle;
    } else if (name == "W" || name == "!DW") {
        if (!needCount(1, 1) || p[0].value < 0.0 || p[0].value > 3.6e6)
            return fail(p.empty() ? t.name_at : p[0].at, name + " takes a dwell of 0..3600000 ms");
        r.dwell_s = p[0].value / 1000.0;
        r.command.kind = CommandKind::Dwell;
    } else if (name == "H") {
        if (!p.empty()) return countError("no parameters");
        r.command.kind = CommandKind::Home;
    } else if (name == "^IN" || name == "IN" || name == "^DF" || name == "DF") {
        if (!p.empty()) return countError("no parameters");
        state_.absolute = true;
        state_.pen_down = false;
        r.command.kind = CommandKind::Setup;
        r.command.repeatable = false;  // it resets the modal state
    } else {
        return fail(t.name_at, "unknown RML-1 command '" + name + "'");
    }
    if (bad_param != std::string::npos) return fail(bad_param, bad_message);
    return r;
}

}  // namespace caustic::postproc
