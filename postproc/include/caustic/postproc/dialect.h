#pragma once
// The machine languages behind one interface, in the spirit of LinuxCNC's
// canonical machining calls: the writers (rml1_writer.h, gcode_writer.h) and
// the streamers' re-entry and abort sequences (machine/) say what the machine
// is to do (set up, move straight to a point, set the speed, start or stop the
// spindle, dwell, end), and the dialect spells it. Machine units live here: a
// language's step, its integer range, how it rounds speeds, its spindle table.
// Which points to cut, and in what order, is the writer's business, not the
// dialect's.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "caustic/planner/machine.h"
#include "caustic/postproc/canonical_move.h"
#include "caustic/postproc/machine_units.h"
#include "caustic/postproc/program.h"

namespace caustic::postproc {

// One command's body, without its terminator.
struct DialectCommand {
    CommandKind kind;
    std::string body;
    bool repeatable = true;  // may run again on resume
};

// Where the machine is, as the writer last told it.
struct ModalPosition {
    StepPoint at;
    bool xy_known = false, z_known = false;
};

// What the streamers know when they resume before command k: the modal state
// the program left (postproc's reader, replayed to k) and how to come back.
struct ReentryState {
    MachineState state;             // before command k
    bool moved = false;             // a move ran before k (else the tip's XY is unknown)
    double safe_z_mm = 0.0;         // the height to travel at: the machine's safe z, or the highest point so far
    double spinup_s = 2.0;          // dwell after the spindle starts (s)
    double plunge_feed_mm_s = 1.0;  // the way down to command k's start (mm/s)
};

class Dialect {
  public:
    virtual ~Dialect() = default;
    virtual Language language() const = 0;
    virtual std::string_view name() const = 0;  // "RML-1", "G-code"

    // ---- Machine units.
    double stepMm() const { return step_mm_; }  // one coordinate step (mm)
    // The integer range of a coordinate in steps, if the language has one.
    virtual std::optional<std::pair<std::int64_t, std::int64_t>> stepRange() const = 0;
    // A speed as written: never faster than `mm_s` (rounded down to the language's unit).
    virtual double speedAsWritten(double mm_s) const = 0;
    // A spindle speed as the machine will run it.
    virtual double rpmAsWritten(double rpm) const = 0;
    // Whether rapids run at the last speed set (RML-1's V) rather than the machine's own (G0).
    virtual bool rapidsUseSetSpeed() const = 0;

    // ---- Text.
    // Appends a command's terminator; returns whether it ended a line.
    virtual bool terminate(std::string& text, bool newline_after_command) const = 0;
    // A comment, if the language has them.
    virtual std::optional<std::string> comment(std::string_view text) const = 0;

    // ---- The canonical calls.
    // Initialise, spindle off, tool up to `safe_z` (steps) where it is; `rapid_z_mm_s` its speed.
    virtual std::vector<DialectCommand> begin(std::int64_t safe_z, double rapid_z_mm_s) const = 0;
    virtual std::vector<DialectCommand> end() const = 0;
    // A speed setting (as written) alone, if the language has one; G-code puts F on the next feed move.
    virtual std::optional<std::string> speed(double mm_s) const = 0;
    // A straight move to `to` from `was`, with the feed `feed_mm_s` if the language
    // puts it on the move (G-code's F; a rapid takes none); returns whether it did.
    virtual bool straight(std::string& body, CommandKind kind, const StepPoint& to, const ModalPosition& was,
                          std::optional<double> feed_mm_s) const = 0;
    virtual std::vector<DialectCommand> spindleOn(double rpm, bool already_on, double spinup_s) const = 0;
    virtual std::string spindleOff() const = 0;

    // ---- The streamers' sequences (whole commands, terminated as the streamer sends them).
    // Puts the machine back as it was before command k: up where the tool is, across at
    // the safe height, the spindle, down to k's start, then the modal state.
    virtual std::vector<std::string> reentry(const ReentryState& r) const = 0;
    // After an abort: the tool raised to `safe_z_mm` where it is, the spindle off.
    virtual std::vector<std::string> raiseAndStop(double safe_z_mm) const = 0;

  protected:
    explicit Dialect(const planner::Machine& m, double step_mm) : m_(m), step_mm_(step_mm) {}
    planner::Machine m_;
    double step_mm_;
};

// The dialect of `language` on `machine`. Throws InputError for a G-code
// resolution that is not a whole number of 10^-6 mm.
std::unique_ptr<Dialect> makeDialect(Language language, const planner::Machine& machine);

// RML-1's spindle table: the !RC code for a spindle speed, linear between
// (spindle_min_rpm, rml_rc_min) and (spindle_max_rpm, rml_rc_max), rounded to
// the nearest code, clamped to the range; and the speed a code stands for.
int rmlSpindleCode(const planner::Machine& machine, double rpm);
double rpmFromRmlSpindleCode(const planner::Machine& machine, int code);

}  // namespace caustic::postproc
