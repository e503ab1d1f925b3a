#pragma once
// A machine program: the bytes of a job (RML-1 or G-code) cut into commands, in
// the order they are sent, with what each one is. The streamer counts, sends and
// resumes commands by their boundaries here; the writers make Programs from a
// Toolpath, the parsers make them from bytes.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "caustic/planner/band_measure.h"
#include "caustic/planner/machine.h"

namespace caustic::postproc {

using planner::Language;  // planner/machine.h: the machine's language is the program's

// What a command does, as far as a sender needs to know.
enum class CommandKind : std::uint8_t {
    Setup,    // modal state: initialisation, units, absolute/relative, plane, !PZ
    Speed,    // a feed or speed setting alone (RML-1 V, VS, !VZ; G-code F alone)
    Spindle,  // spindle on/off or its speed (!MC, !RC; M3 S, M5, S)
    Rapid,    // a positioning move that never cuts (G0; RML-1 PU; the writers' rapids)
    Plunge,   // a feed move down into the material
    Cut,      // a feed move
    Dwell,    // a pause (W, !DW; G4)
    Home,     // return to the machine's home (H; G28)
    End,      // end of program (G-code M2/M30)
    Comment,  // a G-code line with only a comment or nothing (sent nowhere by a careful sender)
};

const char* commandKindName(CommandKind kind);

// One command: its bytes in Program::text, with its terminator (';' or the
// newline) and the whitespace after it, so that consecutive commands tile the text.
struct Command {
    std::uint64_t offset = 0;  // first byte in Program::text
    std::uint32_t length = 0;  // bytes
    std::uint32_t line = 1;    // 1-based line of its first non-blank byte
    CommandKind kind = CommandKind::Setup;
    std::int32_t pass = -1;  // index into Program::passes; -1: the prologue or epilogue
    // Sending it again, once the machine has executed it, changes nothing: an
    // absolute move (re-run along the same path when the tool is at its start or
    // end), a modal setting, a dwell. Relative moves and resets are not.
    bool repeatable = true;
};

// The lattice fine pass's band as the post's self-check measured it on the
// program read back (band_check.h), against the compensated tip path.
struct PassBand {
    planner::Band band;             // the band the pass was planned in
    planner::BandMeasure measured;  // the largest deviation above and below, the length outside
};

// The commands of one toolpath pass: [first_command, end_command).
struct ProgramPass {
    std::string name;  // "draft", "fine"
    std::size_t first_command = 0;
    std::size_t end_command = 0;
    double feed_mm_s = 0.0;         // cutting feed as written (after the machine's limits, rounded down)
    double plunge_feed_mm_s = 0.0;  // plunge feed as written
    double rapid_mm_s = 0.0;        // rapid speed as written (RML-1 V; G-code G0 runs at the machine's own)
    double spindle_rpm = 0.0;       // spindle speed as written (after the speed code)
    double safe_z_mm = 0.0;         // the pass's safe height, rounded up to the machine's grid
    double estimated_s = 0.0;       // estimated run time; 0 when not estimated
    std::optional<PassBand> band;   // the lattice fine pass, when the post checked it
};

// How far quantisation to machine units moved the tip (mm). Heights only ever
// round up; `z_raise` includes the lift that covers the XY rounding (see
// PostOptions::xy_slope_bound).
struct QuantisationReport {
    double max_xy_error_mm = 0.0;  // largest |rounded - planned| in XY (Euclidean)
    double max_z_raise_mm = 0.0;   // largest rounded z - planned z (>= 0)
    double mean_z_raise_mm = 0.0;
    std::size_t points = 0;         // points quantised
    std::size_t merged_points = 0;  // points dropped by the one-sided merge
};

struct Program {
    Language language = Language::Rml1;
    std::string text;               // the bytes, exactly as they are sent
    std::vector<Command> commands;  // in order; they tile `text`
    std::string machine;            // the machine's name, e.g. "Roland EGX-600"
    std::string tool;               // the tool's name, e.g. "C2-171-010K"
    std::vector<ProgramPass> passes;
    double estimated_s = 0.0;  // whole job; 0 when not estimated
    QuantisationReport quantisation;

    std::string_view bytes(const Command& c) const {
        return std::string_view(text).substr(static_cast<std::size_t>(c.offset), c.length);
    }
    std::string_view bytes(std::size_t index) const { return bytes(commands[index]); }
};

// The command's text without its terminator or surrounding whitespace ("Z10,20,-5").
std::string_view commandBody(const Program& program, std::size_t index);

}  // namespace caustic::postproc
