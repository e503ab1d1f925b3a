#include "caustic/postproc/dialect.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string_view>

#include "caustic/core/util/error.h"
#include "number_text.h"

namespace caustic::postproc {
namespace {

using detail::appendFixed;
using detail::appendInt;

// The pieces one after the other. Appended: "G0 Z" + std::string prepends in place, which GCC 12
// reports as an overlapping memcpy at -O3 (a false -Wrestrict, GCC PR 105651).
std::string join(std::initializer_list<std::string_view> pieces) {
    std::string s;
    for (std::string_view p : pieces) s += p;
    return s;
}

// ---- RML-1 (Roland): integer steps, commands end in ';'.
class Rml1Dialect final : public Dialect {
  public:
    explicit Rml1Dialect(const planner::Machine& m) : Dialect(m, planner::programStepMm(m, Language::Rml1)) {}
    Language language() const override { return Language::Rml1; }
    std::string_view name() const override { return "RML-1"; }

    std::optional<std::pair<std::int64_t, std::int64_t>> stepRange() const override {
        return std::pair{static_cast<std::int64_t>(m_.rml_min), static_cast<std::int64_t>(m_.rml_max)};
    }
    double speedAsWritten(double mm_s) const override {
        return std::floor(mm_s * 10.0 + 1e-9) / 10.0;
    }  // V in 0.1 mm/s
    double rpmAsWritten(double rpm) const override { return rpmFromRmlSpindleCode(m_, rmlSpindleCode(m_, rpm)); }
    bool rapidsUseSetSpeed() const override { return true; }

    bool terminate(std::string& text, bool newline) const override {
        text += ';';
        if (newline) text += '\n';
        return newline;
    }
    std::optional<std::string> comment(std::string_view) const override { return std::nullopt; }

    std::vector<DialectCommand> begin(std::int64_t safe, double rapid_z_mm_s) const override {
        std::string pz = "!PZ";
        appendInt(pz, safe);
        pz += ',';
        appendInt(pz, safe);
        // PU / PD move Z at !VZ: only PU is used, to raise the tool at the start.
        return {{CommandKind::Setup, "", false},  // ";;": clears a half-received command
                {CommandKind::Setup, "^IN", false},
                {CommandKind::Spindle, spindleOff()},
                {CommandKind::Setup, "PA"},
                {CommandKind::Setup, pz},
                {CommandKind::Speed, join({"!VZ", trimmedFixed(speedAsWritten(rapid_z_mm_s), 1)})},
                {CommandKind::Rapid, "PU"}};  // up to the safe height where the tool is
    }
    std::vector<DialectCommand> end() const override { return {}; }

    std::optional<std::string> speed(double mm_s) const override {
        std::string s = "V";
        s += trimmedFixed(mm_s, 1);
        return s;
    }

    bool straight(std::string& s, CommandKind, const StepPoint& q, const ModalPosition&,
                  std::optional<double>) const override {
        s += 'Z';
        appendInt(s, q.x);
        s += ',';
        appendInt(s, q.y);
        s += ',';
        appendInt(s, q.z);
        return false;  // the speed is a command of its own (V)
    }

    std::vector<DialectCommand> spindleOn(double rpm, bool already_on, double spinup_s) const override {
        std::vector<DialectCommand> out;
        std::string s = "!RC";
        appendInt(s, rmlSpindleCode(m_, rpm));
        out.push_back({CommandKind::Spindle, s});
        if (!already_on) out.push_back({CommandKind::Spindle, "!MC1"});
        if (spinup_s > 0.0) {
            std::string w = "W";
            appendInt(w, std::llround(spinup_s * 1000.0));
            out.push_back({CommandKind::Dwell, w});
        }
        return out;
    }
    std::string spindleOff() const override { return "!MC0"; }

    std::vector<std::string> reentry(const ReentryState& r) const override {
        const MachineState& s = r.state;
        const planner::Machine& machine = m_;
        const long zs = stepsUp(r.safe_z_mm);
        const long x = steps(s.position_mm.x_mm), y = steps(s.position_mm.y_mm), z = steps(s.position_mm.z_mm);
        const double vz = s.z_speed_mm_s > 0.0 ? s.z_speed_mm_s : machine.rapid_z_mm_s;
        std::vector<std::string> out;
        out.push_back("PA;");
        out.push_back(speedCommand("!VZ", std::min(vz, machine.rapid_z_mm_s)));
        out.push_back(command("!PZ", {zs, zs}));
        out.push_back("PU;");
        out.push_back(speedCommand("V", machine.rapid_xy_mm_s));
        out.push_back(command("Z", {x, y, zs}));
        if (s.spindle_on) {
            out.push_back(command("!RC", {rmlSpindleCode(machine, s.spindle_rpm)}));
            out.push_back("!MC1;");
            out.push_back(command("W", {std::lround(r.spinup_s * 1000.0)}));
        }
        out.push_back(
            speedCommand("V", std::min(r.plunge_feed_mm_s, s.feed_mm_s > 0.0 ? s.feed_mm_s : r.plunge_feed_mm_s)));
        out.push_back(command("Z", {x, y, z}));
        if (s.feed_mm_s > 0.0) out.push_back(speedCommand("V", s.feed_mm_s));
        if (s.xy_speed_mm_s > 0.0) out.push_back(speedCommand("VS", s.xy_speed_mm_s));
        if (s.z_speed_mm_s > 0.0) out.push_back(speedCommand("!VZ", s.z_speed_mm_s));
        out.push_back(command("!PZ", {steps(s.pen_down_z_mm), steps(s.pen_up_z_mm)}));
        if (!s.absolute) out.push_back("PR;");
        if (!s.spindle_on) out.push_back("!MC0;");
        return out;
    }

    std::vector<std::string> raiseAndStop(double safe_z_mm) const override {
        const long zs = stepsUp(safe_z_mm);
        return {command("!PZ", {zs, zs}), "PU;", "!MC0;"};
    }

  private:
    long steps(double mm) const { return std::lround(mm * m_.rml_steps_per_mm); }
    long stepsUp(double mm) const { return static_cast<long>(std::ceil(mm * m_.rml_steps_per_mm - 1e-9)); }
    // `name` and its integer arguments, comma-separated, ending in ';' ("!PZ-40,200;"); appended (see join).
    static std::string command(std::string_view name, std::initializer_list<long> args) {
        std::string c(name);
        for (const long* a = args.begin(); a != args.end(); ++a) {
            if (a != args.begin()) c += ',';
            appendInt(c, *a);
        }
        c += ';';
        return c;
    }
    // A re-entry speed command: to 0.1 mm/s, at least 0.1 ("V2.5;").
    static std::string speedCommand(std::string_view name, double mm_s) {
        std::string c(name);
        c += fixed(std::max(0.1, std::round(mm_s * 10.0) / 10.0), 1);
        c += ';';
        return c;
    }
};

// ---- G-code (grbl dialect): decimal millimetres on the resolution's grid, one block a line.
class GcodeDialect final : public Dialect {
  public:
    explicit GcodeDialect(const planner::Machine& m) : Dialect(m, planner::programStepMm(m, Language::Gcode)) {
        // The grid: step_mm = grid_units * 10^-decimals exactly.
        for (decimals_ = 0; decimals_ <= 6; ++decimals_) {
            const double u = step_mm_ * std::pow(10.0, decimals_);
            if (std::abs(u - std::round(u)) < 1e-9 * std::max(1.0, u)) {
                grid_units_ = static_cast<std::int64_t>(std::llround(u));
                break;
            }
        }
        if (decimals_ > 6)
            throw InputError("machine resolution " + trimmedFixed(step_mm_, 9) +
                             " mm is not a whole number of micrometres/10");
    }
    Language language() const override { return Language::Gcode; }
    std::string_view name() const override { return "G-code"; }

    std::optional<std::pair<std::int64_t, std::int64_t>> stepRange() const override { return std::nullopt; }
    double speedAsWritten(double mm_s) const override {
        return std::floor(mm_s * 60.0 * 10.0 + 1e-9) / 600.0;
    }  // F in 0.1 mm/min
    double rpmAsWritten(double rpm) const override {
        return std::round(std::clamp(rpm, m_.spindle_min_rpm, m_.spindle_max_rpm));
    }
    bool rapidsUseSetSpeed() const override { return false; }

    bool terminate(std::string& text, bool) const override {
        text += '\n';
        return true;
    }
    std::optional<std::string> comment(std::string_view text) const override {
        std::string s = "(";
        for (char ch : text) {
            const auto c = static_cast<unsigned char>(ch);
            s += (ch == '(' || ch == ')' || c < 0x20 || c >= 0x7f) ? '_' : ch;
        }
        s += ')';
        return s;
    }

    std::vector<DialectCommand> begin(std::int64_t safe, double) const override {
        std::string s = "G0 Z";
        appendFixed(s, safe * grid_units_, decimals_);
        return {{CommandKind::Setup, "G21 G90 G94"},
                {CommandKind::Setup, "G17"},
                {CommandKind::Spindle, spindleOff()},
                {CommandKind::Rapid, s}};
    }
    std::vector<DialectCommand> end() const override { return {{CommandKind::End, "M2"}}; }

    std::optional<std::string> speed(double) const override { return std::nullopt; }

    bool straight(std::string& s, CommandKind kind, const StepPoint& q, const ModalPosition& was,
                  std::optional<double> feed_mm_s) const override {
        const bool rapid = kind == CommandKind::Rapid;
        s += rapid ? "G0" : "G1";
        auto word = [&](char letter, std::int64_t v, std::int64_t before) {
            if (was.xy_known && v == before) return;
            s += ' ';
            s += letter;
            appendFixed(s, v * grid_units_, decimals_);
        };
        word('X', q.x, was.at.x);
        word('Y', q.y, was.at.y);
        if (!(was.xy_known || was.z_known) || q.z != was.at.z) {
            s += " Z";
            appendFixed(s, q.z * grid_units_, decimals_);
        }
        if (rapid || !feed_mm_s) return false;
        s += " F";
        s += trimmedFixed(*feed_mm_s * 60.0, 1);
        return true;
    }

    std::vector<DialectCommand> spindleOn(double rpm, bool, double spinup_s) const override {
        std::vector<DialectCommand> out;
        std::string s = "S";
        appendInt(s, std::llround(rpmAsWritten(rpm)));
        s += " M3";
        out.push_back({CommandKind::Spindle, s});
        if (spinup_s > 0.0) out.push_back({CommandKind::Dwell, join({"G4 P", trimmedFixed(spinup_s, 3)})});
        return out;
    }
    std::string spindleOff() const override { return "M5"; }

    std::vector<std::string> reentry(const ReentryState& r) const override {
        const MachineState& s = r.state;
        const double feed = s.feed_mm_s;
        std::vector<std::string> out;
        out.push_back("G21 G90 G94 G17");
        out.push_back(join({"G0 Z", num(r.safe_z_mm)}));
        if (r.moved) out.push_back(join({"G0 X", num(s.position_mm.x_mm), " Y", num(s.position_mm.y_mm)}));
        if (s.spindle_on) {
            out.push_back(join({"S", num(s.spindle_rpm), " M3"}));
            out.push_back(join({"G4 P", num(r.spinup_s)}));
        }
        const double plunge = std::min(r.plunge_feed_mm_s, feed > 0.0 ? feed : r.plunge_feed_mm_s);
        if (r.moved) out.push_back(join({"G1 Z", num(s.position_mm.z_mm), " F", num(plunge * 60.0)}));
        if (feed > 0.0 && !s.inches) out.push_back(join({"F", num(feed * 60.0)}));
        if (s.rapid_mode) out.push_back("G0");
        if (!s.absolute) out.push_back("G91");
        if (s.inches) {
            out.push_back("G20");
            if (feed > 0.0) out.push_back(join({"F", num(feed * 60.0 / 25.4)}));
        }
        if (!s.spindle_on) out.push_back("M5");
        return out;
    }

    std::vector<std::string> raiseAndStop(double safe_z_mm) const override {
        return {"$X", "G21 G90", join({"G0 Z", num(safe_z_mm)}), "M5"};
    }

  private:
    // A re-entry number: to 10^-4, trailing zeros dropped, never "-0".
    static std::string num(double v) { return trimmedFixed(v, 4); }

    int decimals_ = 0;
    std::int64_t grid_units_ = 1;
};

}  // namespace

std::unique_ptr<Dialect> makeDialect(Language language, const planner::Machine& machine) {
    if (language == Language::Rml1) return std::make_unique<Rml1Dialect>(machine);
    return std::make_unique<GcodeDialect>(machine);
}

int rmlSpindleCode(const planner::Machine& m, double rpm) {
    if (m.spindle_max_rpm <= m.spindle_min_rpm || m.rml_rc_max <= m.rml_rc_min) return m.rml_rc_min;
    const double t = (rpm - m.spindle_min_rpm) / (m.spindle_max_rpm - m.spindle_min_rpm);
    const long code = std::lround(m.rml_rc_min + t * (m.rml_rc_max - m.rml_rc_min));
    return static_cast<int>(std::clamp<long>(code, m.rml_rc_min, m.rml_rc_max));
}

double rpmFromRmlSpindleCode(const planner::Machine& m, int code) {
    if (m.rml_rc_max <= m.rml_rc_min) return m.spindle_min_rpm;
    const double t = static_cast<double>(std::clamp(code, m.rml_rc_min, m.rml_rc_max) - m.rml_rc_min) /
                     (m.rml_rc_max - m.rml_rc_min);
    return m.spindle_min_rpm + t * (m.spindle_max_rpm - m.spindle_min_rpm);
}

}  // namespace caustic::postproc
