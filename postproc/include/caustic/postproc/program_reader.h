#pragma once
// The parsers: RML-1 and G-code bytes into a Program (the commands and their
// boundaries) and canonical moves. Two entry points:
//  - parseProgram: a whole file, every error collected with its line and column;
//  - ProgramReader: the same parser, stateful, fed one command (or any chunk of
//    bytes) at a time, for a device simulator that receives a stream.
//
// RML-1 (docs/machining.md): commands end in ';'; blanks (space, tab, CR, LF) between
// and inside commands are ignored. Understood: PA, PR, PU, PD, Z, V, VS, !VZ, !PZ,
// !MC, !RC, W, !DW, H, ^IN, ^DF, IN, DF, and empty commands (";;"). Coordinates
// are integers in machine steps inside the parameter range. A device-control
// escape (ESC) is not part of a program and is reported.
// G-code (grbl dialect, as LinuxCNC reads it): one block per line; comments in
// parentheses or after ';'; N line numbers; G0 G1 G4 G17 G20 G21 G28 G54 G90 G91
// G94, M2 M3 M5 M30, F S P X Y Z. Arcs, M4, tool changes and anything else are
// reported as unsupported, not guessed.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "caustic/planner/machine.h"
#include "caustic/postproc/canonical_move.h"
#include "caustic/postproc/program.h"

namespace caustic::postproc {

struct SourceLocation {
    std::uint64_t offset = 0;  // byte offset
    std::uint32_t line = 1;    // 1-based
    std::uint32_t column = 1;  // 1-based, in bytes
};

struct ParseError {
    SourceLocation at;
    std::string message;
    std::string describe() const;  // "line L, column C: message"
};

struct ReadOptions {
    // The machine: RML-1 steps of 1 / rml_steps_per_mm inside [rml_min, rml_max],
    // !RC codes rml_rc_min..rml_rc_max over its spindle range (planner/machine.h).
    planner::Machine machine;
    planner::Point3 start_mm;              // where the tip is before the first move (mm)
    double gcode_max_abs_value = 1e6;      // largest |number| accepted in a G-code word
    std::size_t max_command_bytes = 4096;  // longer commands are reported (and skipped)
    std::size_t max_errors = 100;          // parseProgram stops collecting after this many
};

// One executed command: where it is and what it did.
struct ReadCommand {
    Command command;             // boundaries, kind, repeatable (pass -1)
    SourceLocation at;           // its first non-blank byte
    std::size_t first_move = 0;  // its moves: [first_move, first_move + move_count) of the moves vector
    std::size_t move_count = 0;
    double dwell_s = 0.0;  // a Dwell's duration (s)
    bool ok = true;        // false: it was reported in `error` and changed nothing
    ParseError error;
};

// Where the first complete command of `bytes` ends (one past its terminator:
// ';' for RML-1, '\n' for G-code), or std::string_view::npos if none is complete.
std::size_t commandEnd(Language language, std::string_view bytes);

class ProgramReader {
  public:
    explicit ProgramReader(Language language, ReadOptions options = {});

    // Executes one command (its bytes, with or without the terminator) on the
    // state left by the commands before it; its moves are appended to `moves`.
    // A malformed command changes nothing and comes back with ok = false.
    // `at` locates the command's first byte, for the messages.
    ReadCommand execute(std::string_view command, std::vector<CanonicalMove>& moves, SourceLocation at = {});

    const MachineState& state() const { return state_; }
    Language language() const { return language_; }
    const ReadOptions& options() const { return options_; }

  private:
    ReadCommand executeRml1(std::string_view command, std::vector<CanonicalMove>& moves, SourceLocation at);
    ReadCommand executeGcode(std::string_view command, std::vector<CanonicalMove>& moves, SourceLocation at);

    Language language_;
    ReadOptions options_;
    MachineState state_;
    std::uint64_t commands_ = 0;  // commands executed, for CanonicalMove::command
};

struct ParsedProgram {
    Program program;                   // commands with their kinds; no passes unless a sidecar adds them
    std::vector<CanonicalMove> moves;  // in order; CanonicalMove::command indexes program.commands
    std::vector<std::pair<std::uint64_t, double>> dwells;  // (command, seconds) of each Dwell
    std::vector<ParseError> errors;                        // empty for a good program (at most ReadOptions::max_errors)
    MachineState final_state;
};

// Parses a whole program. Never throws for bad bytes: they are in `errors`.
ParsedProgram parseProgram(Language language, std::string_view bytes, const ReadOptions& options = {});

// The language a file name implies: .rml/.prn/.rol → RML-1, .nc/.gcode/.ngc/.tap → G-code.
// Throws InputError naming the file otherwise.
Language languageOfFile(const std::filesystem::path& path);

// Reads and parses a program file; throws InputError "<file>: line L, column C: ..."
// at its first error, or if it cannot be read.
ParsedProgram readProgramFile(const std::filesystem::path& path, Language language, const ReadOptions& options = {});

}  // namespace caustic::postproc
