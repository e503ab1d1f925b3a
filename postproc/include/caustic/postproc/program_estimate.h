#pragma once
// How long a program runs and what it asks of the link, from its parsed moves,
// with the planner's time estimator (planner/estimate.h: trapezoidal velocity,
// junction cornering). The bytes are the program's own, command by command.
//
// The moves of each pass are cut into runs of one kind and one programmed speed,
// each a planner pass that starts and ends at rest, which at the speed changes of
// a posted program (plunge, retract: right-angle corners) costs little. Kinds:
// G0, any move with the spindle off, and a straight retract up are rapids; so is
// a Feed move at the pass's rapid speed above its safe height (RML-1 has one
// speed, V, for every Z move; the sidecar says which is the rapid one); a
// straight move down is a plunge; the rest are cuts. Dwells add their time.

#include <string>
#include <vector>

#include "caustic/planner/estimate.h"
#include "caustic/planner/machine.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::postproc {

struct ProgramPassEstimate {
    std::string name;
    std::size_t commands = 0;
    std::size_t moves = 0;
    double time_s = 0.0;  // motion time (s)
    double distance_mm = 0.0;
    double cut_mm = 0.0;  // feed moves (Cut and Plunge)
    double rapid_mm = 0.0;
    double bytes = 0.0;                // its commands' bytes
    double link_bytes_s = 0.0;         // bytes / time: what the link must carry on average (B/s)
    double peak_link_bytes_s = 0.0;    // the highest rate over a window of moves (the planner's window), B/s
    double link_limited_time_s = 0.0;  // time when the link's capacity is counted (s)
    bool link_keeps_up = true;         // peak_link_bytes_s <= the link's capacity
};

struct ProgramEstimate {
    std::vector<ProgramPassEstimate> passes;  // the program's passes; then "(outside passes)" if it moves there
    double time_s = 0.0;
    double distance_mm = 0.0;
    double cut_mm = 0.0;
    double bytes = 0.0;
    double link_limited_time_s = 0.0;
    double link_capacity_bytes_s = 0.0;  // baud / frame bits (B/s)
};

// `parsed.program.passes` say which commands make a pass; without any, the
// whole program is one pass named "program".
ProgramEstimate estimateProgram(const ParsedProgram& parsed, const planner::Machine& machine,
                                const planner::EstimateOptions& options = {});

}  // namespace caustic::postproc
