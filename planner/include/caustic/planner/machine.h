#pragma once
// The mill: its working envelope, resolution, speeds, acceleration, spindle
// and serial link (docs/machining.md). Values come from a machine file
// (configs/machines/*.toml, read by pipeline/config/machine_config.h); the defaults
// below equal configs/machines/egx-600.toml. What is unverified for the EGX-600
// is marked so, here and in the file.

#include <cstdint>
#include <string>
#include <string_view>

namespace caustic::planner {

// The program language a machine speaks.
enum class Language : std::uint8_t {
    Rml1,   // Roland RML-1 (mode 2 and the common 3D commands), commands end in ';'
    Gcode,  // grbl-dialect G-code, one block per line
};

// "rml" or "gcode", as machine files, sidecars and flags spell it.
std::string_view toString(Language language);
// The inverse; throws InputError naming `what` for anything else.
Language parseLanguage(std::string_view name, const std::string& what);

struct Machine {
    std::string name = "Roland EGX-600";
    Language language = Language::Rml1;  // the program language it speaks (machine file: "rml" or "gcode")

    // The working envelope: the box the tool tip can reach, in the machine's own
    // (table) coordinates, with z = 0 the lowest tip position, on the table top.
    double envelope_x_mm = 610.0;
    double envelope_y_mm = 407.0;
    double envelope_z_mm = 42.0;
    double resolution_mm = 0.01;     // software resolution: one RML step (mm)
    double repeatability_mm = 0.05;  // repeat accuracy (mm), for reports only
    // The drive's own step (mm): where the machine can actually stand. A
    // commanded point is rounded to it; between two points the machine moves
    // straight at this step. 0: not known, taken as the program's unit.
    // The EGX-600's is UNVERIFIED (0.0025 mm recalled from its brochure; a test cut settles it).
    double mechanical_step_xy_mm = 0.0025;
    double mechanical_step_z_mm = 0.0025;

    // Speeds. The EGX-600's limits are from its brochure as remembered, unverified.
    double max_feed_xy_mm_s = 100.0;  // fastest XY feed a V / VS command may ask for (mm/s), unverified
    double max_feed_z_mm_s = 30.0;    // fastest Z feed (mm/s), unverified
    double rapid_xy_mm_s = 100.0;     // speed of pen-up / rapid moves in XY (mm/s), unverified
    double rapid_z_mm_s = 30.0;       // speed of rapid moves in Z (mm/s), unverified

    // Motion model for the time estimate (trapezoidal velocity, estimate.h).
    // UNVERIFIED for the EGX-600: no public figure; calibrate from a measured
    // run (calibrateEstimate) and write the result into the machine file.
    double acceleration_mm_s2 = 500.0;    // path acceleration (mm/s^2), unverified
    double junction_deviation_mm = 0.01;  // cornering: grbl-style junction deviation (mm), unverified

    // The serial link.
    int baud_rate = 9600;        // RS-232C bits per second
    int frame_bits = 10;         // bits on the wire per byte: 8N1 = start + 8 + stop
    int rml_steps_per_mm = 100;  // RML-1 coordinate units per mm (0.01 mm steps on the EGX)
    int rml_min = -32768;        // smallest RML-1 integer parameter (RML-1 guideline)
    int rml_max = 32767;         // largest RML-1 integer parameter
    // The mill's receive buffer (bytes). UNVERIFIED for the EGX-600. A mill that
    // answers ESC.B tells its own; for one that answers no status queries this
    // bounds what may have been sent and not run, so `send --resume` backs off
    // this far: too large repeats more (safe), too small may skip commands.
    long rml_buffer_bytes = 2048;

    // The spindle.
    double spindle_min_rpm = 8000.0;   // slowest spindle speed (rev/min)
    double spindle_max_rpm = 30000.0;  // fastest spindle speed (rev/min)
    int rml_rc_min = 1;                // !RC code for spindle_min_rpm (Vectric post for EGX-400/600: unverified)
    int rml_rc_max = 15;               // !RC code for spindle_max_rpm; codes in between are linear (unverified)

    double safe_z_mm = 5.0;  // retract height above the stock's top face for rapids (mm)
};

// The lattice a program for this machine can put a vertex on, per axis (mm):
// the smallest step that is a whole number of the language's unit (RML-1:
// 1 / rml_steps_per_mm; G-code: resolution_mm) and of the mechanical step, so
// that a commanded point is where the machine stands. When the two have no
// common multiple up to 0.1 mm (or no mechanical step is given), the program's unit.
struct Lattice {
    double xy_mm = 0.01;
    double z_mm = 0.01;
};
Lattice machineLattice(const Machine& machine, Language language);
// The program's unit of a language (mm): 1 / rml_steps_per_mm for RML-1, resolution_mm for G-code.
double programStepMm(const Machine& machine, Language language);

// Bytes per second the serial link carries: baud_rate / frame_bits (960 at 9600 8N1).
double linkBytesPerSecond(const Machine& machine);

// Throws InputError naming `what` for a machine that cannot be: an envelope,
// resolution, speed, acceleration or baud rate <= 0, a junction deviation or mechanical step < 0,
// an empty or inverted RML or spindle range.
void validate(const Machine& machine, const std::string& what);

}  // namespace caustic::planner
