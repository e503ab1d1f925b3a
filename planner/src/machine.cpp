#include "caustic/planner/machine.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include "caustic/core/util/error.h"

namespace caustic::planner {

std::string_view toString(Language l) { return l == Language::Rml1 ? "rml" : "gcode"; }

Language parseLanguage(std::string_view name, const std::string& what) {
    if (name == "rml") return Language::Rml1;
    if (name == "gcode") return Language::Gcode;
    throw InputError(what + " must be \"rml\" or \"gcode\", got \"" + std::string(name) + "\"");
}

double programStepMm(const Machine& m, Language language) {
    return language == Language::Rml1 ? 1.0 / static_cast<double>(m.rml_steps_per_mm) : m.resolution_mm;
}

namespace {
// The smallest common multiple of two steps (mm), in whole picometres; `unit` when none up to 0.1 mm.
double commonStep(double unit, double mechanical) {
    if (!(mechanical > 0.0)) return unit;
    constexpr double kPm = 1e9;  // picometres per mm
    const double a = std::round(unit * kPm), b = std::round(mechanical * kPm);
    if (a < 1.0 || b < 1.0 || std::abs(a - unit * kPm) > 1e-3 * a || std::abs(b - mechanical * kPm) > 1e-3 * b)
        return unit;
    const auto ia = static_cast<long long>(a), ib = static_cast<long long>(b);
    const long long l = ia / std::gcd(ia, ib) * ib;
    if (l > static_cast<long long>(0.1 * kPm)) return unit;
    return static_cast<double>(l / ia) * unit;  // a whole number of program units, exactly as the writer counts them
}
}  // namespace

Lattice machineLattice(const Machine& m, Language language) {
    const double unit = programStepMm(m, language);
    return {commonStep(unit, m.mechanical_step_xy_mm), commonStep(unit, m.mechanical_step_z_mm)};
}

double linkBytesPerSecond(const Machine& m) { return static_cast<double>(m.baud_rate) / m.frame_bits; }

namespace {
void positive(const std::string& what, const char* key, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) throw InputError(what + ": " + key + " must be > 0, got " + std::to_string(v));
}
}  // namespace

void validate(const Machine& m, const std::string& what) {
    positive(what, "envelope_x_mm", m.envelope_x_mm);
    positive(what, "envelope_y_mm", m.envelope_y_mm);
    positive(what, "envelope_z_mm", m.envelope_z_mm);
    positive(what, "resolution_mm", m.resolution_mm);
    positive(what, "repeatability_mm", m.repeatability_mm);
    for (const auto& [key, v] : {std::pair<const char*, double>{"mechanical_step_xy_mm", m.mechanical_step_xy_mm},
                                 {"mechanical_step_z_mm", m.mechanical_step_z_mm}})
        if (!(v >= 0.0) || !std::isfinite(v))
            throw InputError(what + ": " + key + " must be >= 0, got " + std::to_string(v));
    positive(what, "max_feed_xy_mm_s", m.max_feed_xy_mm_s);
    positive(what, "max_feed_z_mm_s", m.max_feed_z_mm_s);
    positive(what, "rapid_xy_mm_s", m.rapid_xy_mm_s);
    positive(what, "rapid_z_mm_s", m.rapid_z_mm_s);
    positive(what, "acceleration_mm_s2", m.acceleration_mm_s2);
    if (!(m.junction_deviation_mm >= 0.0) || !std::isfinite(m.junction_deviation_mm))
        throw InputError(what + ": junction_deviation_mm must be >= 0, got " + std::to_string(m.junction_deviation_mm));
    if (m.baud_rate <= 0) throw InputError(what + ": baud_rate must be > 0, got " + std::to_string(m.baud_rate));
    if (m.frame_bits <= 0) throw InputError(what + ": frame_bits must be > 0, got " + std::to_string(m.frame_bits));
    if (m.rml_steps_per_mm <= 0)
        throw InputError(what + ": rml_steps_per_mm must be > 0, got " + std::to_string(m.rml_steps_per_mm));
    if (m.rml_buffer_bytes <= 0 || m.rml_buffer_bytes > (1l << 30))
        throw InputError(what + ": rml_buffer_bytes must be in 1..2^30, got " + std::to_string(m.rml_buffer_bytes));
    if (m.rml_min >= m.rml_max)
        throw InputError(what + ": rml_min must be below rml_max, got " + std::to_string(m.rml_min) + " and " +
                         std::to_string(m.rml_max));
    positive(what, "spindle_min_rpm", m.spindle_min_rpm);
    if (!(m.spindle_max_rpm >= m.spindle_min_rpm))
        throw InputError(what + ": spindle_max_rpm must be >= spindle_min_rpm, got " +
                         std::to_string(m.spindle_max_rpm));
    if (m.rml_rc_min > m.rml_rc_max)
        throw InputError(what + ": rml_rc_min must not exceed rml_rc_max, got " + std::to_string(m.rml_rc_min) +
                         " and " + std::to_string(m.rml_rc_max));
    positive(what, "safe_z_mm", m.safe_z_mm);
}

}  // namespace caustic::planner
