// The G-code parser, grbl dialect (see program_reader.h for what it understands).

#include <cmath>
#include <optional>
#include <string>

#include "caustic/core/util/format.h"
#include "caustic/postproc/program_reader.h"
#include "reader_support.h"

namespace caustic::postproc {
namespace {

using detail::isBlank;

struct Word {
    char letter = 0;
    double value = 0.0;
    bool integer = true;
    std::size_t at = 0;
};

}  // namespace

ReadCommand ProgramReader::executeGcode(std::string_view s, std::vector<CanonicalMove>& moves, SourceLocation at) {
    ReadCommand r;
    r.command.kind = CommandKind::Comment;
    std::size_t first = 0;
    while (first < s.size() && isBlank(s[first])) ++first;
    r.at = detail::advance(at, s, first);
    auto fail = [&](std::size_t k, std::string message) {
        r.ok = false;
        r.error = {detail::advance(at, s, k), std::move(message)};
        return r;
    };
    // One block: the bytes up to the first newline (a trailing "\r\n" or "\n" is allowed).
    std::string_view line = s;
    if (const std::size_t nl = line.find('\n'); nl != std::string_view::npos) {
        if (line.find_first_not_of(" \t\r\n", nl) != std::string_view::npos)
            return fail(nl + 1, "more than one block (text after the newline)");
        line = line.substr(0, nl);
    }
    if (const std::size_t bad = detail::firstBadByte(line); bad != std::string_view::npos) {
        const auto c = static_cast<unsigned char>(line[bad]);
        return fail(bad, (c >= 0x80 ? "non-ASCII byte " : "control byte ") + detail::byteName(c));
    }

    // Words, with comments removed.
    std::vector<Word> words;
    std::size_t i = 0;
    while (i < line.size()) {
        const char c = line[i];
        if (isBlank(c)) {
            ++i;
            continue;
        }
        if (c == '(') {
            const std::size_t close = line.find(')', i);
            if (close == std::string_view::npos) return fail(i, "comment without ')'");
            const std::size_t nested = line.find('(', i + 1);
            if (nested != std::string_view::npos && nested < close) return fail(nested, "nested comment");
            i = close + 1;
            continue;
        }
        if (c == ';') break;
        if (c == '%') {
            if (!words.empty() || line.find_first_not_of(" \t\r", i + 1) != std::string_view::npos)
                return fail(i, "'%' must be alone on its line");
            ++i;
            continue;
        }
        if (c == '/') return fail(i, "block delete ('/') is not supported");
        if (c == '$') return fail(i, "grbl system command ('$') in a program");
        const char letter = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        if (letter < 'A' || letter > 'Z') return fail(i, std::string("unexpected character '") + c + "'");
        std::size_t j = i + 1;
        while (j < line.size() && (line[j] == ' ' || line[j] == '\t')) ++j;
        const detail::Number n = detail::readNumber(line, j);
        if (n.length == 0) return fail(j, std::string("word '") + letter + "' without a number");
        if (n.too_long) return fail(j, "number with more digits than a double holds exactly");
        if (std::abs(n.value) > options_.gcode_max_abs_value)
            return fail(j, "number " + std::string(line.substr(j, n.length)) +
                               " is out of range (|v| <= " + trimmedFixed(options_.gcode_max_abs_value, 6) + ")");
        words.push_back({letter, n.value, n.integer, i});
        i = j + n.length;
    }
    if (words.empty()) return r;  // blank, comment or '%'

    // Sort the words into what the block says.
    std::optional<int> motion;  // 0, 1
    std::size_t motion_at = 0;
    bool dwell = false, home = false;
    std::optional<bool> spindle;  // M3 / M5
    bool end = false, setup = false;
    std::optional<bool> absolute, inches;
    std::optional<double> x, y, z, f, sp, pv;
    std::size_t f_at = 0, s_at = 0, p_at = 0;
    for (const Word& w : words) {
        auto once = [&](std::optional<double>& slot) -> bool {
            if (slot) return false;
            slot = w.value;
            return true;
        };
        switch (w.letter) {
            case 'G': {
                if (!w.integer && w.value != std::floor(w.value))
                    return fail(w.at, "unsupported G-code G" + trimmedFixed(w.value, 6));
                const int g = static_cast<int>(w.value);
                if (g == 0 || g == 1) {
                    if (motion || dwell || home) return fail(w.at, "two motion commands in one block");
                    motion = g;
                    motion_at = w.at;
                } else if (g == 4) {
                    if (motion || dwell || home) return fail(w.at, "two motion commands in one block");
                    dwell = true;
                } else if (g == 28) {
                    if (motion || dwell || home) return fail(w.at, "two motion commands in one block");
                    home = true;
                } else if (g == 20 || g == 21) {
                    inches = g == 20;
                    setup = true;
                } else if (g == 90 || g == 91) {
                    absolute = g == 90;
                    setup = true;
                } else if (g == 17 || g == 54 || g == 94) {
                    setup = true;
                } else if (g == 2 || g == 3) {
                    return fail(w.at, "arcs (G" + std::to_string(g) + ") are not supported");
                } else {
                    return fail(w.at, "unsupported G-code G" + trimmedFixed(w.value, 6));
                }
                break;
            }
            case 'M': {
                const int m = w.integer ? static_cast<int>(w.value) : -1;
                if (m == 3 || m == 5) {
                    if (spindle) return fail(w.at, "two spindle commands in one block");
                    spindle = m == 3;
                } else if (m == 2 || m == 30) {
                    end = true;
                } else if (m == 4) {
                    return fail(w.at, "counter-clockwise spindle (M4) is not supported");
                } else if (m == 6) {
                    return fail(w.at, "tool changes (M6) are not supported");
                } else {
                    return fail(w.at, "unsupported M-code M" + trimmedFixed(w.value, 6));
                }
                break;
            }
            case 'X':
                if (!once(x)) return fail(w.at, "X twice in one block");
                break;
            case 'Y':
                if (!once(y)) return fail(w.at, "Y twice in one block");
                break;
            case 'Z':
                if (!once(z)) return fail(w.at, "Z twice in one block");
                break;
            case 'F':
                if (!once(f)) return fail(w.at, "F twice in one block");
                f_at = w.at;
                break;
            case 'S':
                if (!once(sp)) return fail(w.at, "S twice in one block");
                s_at = w.at;
                break;
            case 'P':
                if (!once(pv)) return fail(w.at, "P twice in one block");
                p_at = w.at;
                break;
            case 'N':
                if (!w.integer || w.value < 0) return fail(w.at, "a line number N must be a whole number >= 0");
                break;
            default:
                return fail(w.at, std::string("unsupported word '") + w.letter + "'");
        }
    }
    const bool axes = x || y || z;
    if (pv && !dwell) return fail(p_at, "P without G4");
    if (dwell && axes) return fail(words.front().at, "G4 with axis words");
    if (dwell && !pv) return fail(words.front().at, "G4 without P (seconds)");
    if (home && axes) return fail(words.front().at, "G28 with axis words (an intermediate point) is not supported");

    // Execute in the interpreter's order: feed, spindle speed, spindle, dwell,
    // units and distance mode, home, motion, end.
    r.command.kind = CommandKind::Setup;
    if (f) {
        if (!(*f > 0.0)) return fail(f_at, "feed F must be > 0 mm/min, got " + trimmedFixed(*f, 6));
        state_.feed_mm_s = *f / 60.0 * (inches.value_or(state_.inches) ? 25.4 : 1.0);
        r.command.kind = CommandKind::Speed;
    }
    if (sp) {
        if (*sp < 0.0) return fail(s_at, "spindle speed S must be >= 0, got " + trimmedFixed(*sp, 6));
        state_.spindle_rpm = *sp;
        r.command.kind = CommandKind::Spindle;
    }
    if (spindle) {
        state_.spindle_on = *spindle;
        r.command.kind = CommandKind::Spindle;
    }
    if (dwell) {
        if (*pv < 0.0) return fail(p_at, "dwell P must be >= 0 s, got " + trimmedFixed(*pv, 6));
        r.dwell_s = *pv;
        r.command.kind = CommandKind::Dwell;
    }
    if (inches) state_.inches = *inches;
    if (absolute) state_.absolute = *absolute;
    if (setup && r.command.kind == CommandKind::Setup) r.command.kind = CommandKind::Setup;
    if (home) {
        r.command.kind = CommandKind::Home;
        r.command.repeatable = true;
    }
    if (motion) state_.rapid_mode = *motion == 0;
    if (axes) {
        const double unit = state_.inches ? 25.4 : 1.0;
        const planner::Point3 from = state_.position_mm;
        planner::Point3 to = from;
        auto axis = [&](const std::optional<double>& v, double start, double& into) {
            if (v) into = state_.absolute ? *v * unit : start + *v * unit;
        };
        axis(x, from.x_mm, to.x_mm);
        axis(y, from.y_mm, to.y_mm);
        axis(z, from.z_mm, to.z_mm);
        CanonicalMove m;
        m.from_mm = from;
        m.to_mm = to;
        m.motion = state_.rapid_mode ? Motion::Rapid : Motion::Feed;
        if (!state_.rapid_mode) {
            if (!(state_.feed_mm_s > 0.0))
                return fail(motion ? motion_at : words.front().at, "feed move with no feed rate (F) set");
            m.feed_mm_s = state_.feed_mm_s;
        }
        m.spindle_on = state_.spindle_on;
        m.spindle_rpm = state_.spindle_rpm;
        m.command = commands_;
        moves.push_back(m);
        state_.position_mm = to;
        if (state_.rapid_mode)
            r.command.kind = CommandKind::Rapid;
        else
            r.command.kind = (to.x_mm == from.x_mm && to.y_mm == from.y_mm && to.z_mm < from.z_mm) ? CommandKind::Plunge
                                                                                                   : CommandKind::Cut;
        r.command.repeatable = state_.absolute;
    }
    if (end) {
        state_.ended = true;
        state_.spindle_on = false;  // M2 / M30 stop the spindle
        if (!axes) r.command.kind = CommandKind::End;
    }
    return r;
}

}  // namespace caustic::postproc
