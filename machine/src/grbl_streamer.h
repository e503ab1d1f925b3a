#pragma once
// The grbl half of the streamer (streamer.h describes it); internal.

#include "caustic/machine/streamer.h"

namespace caustic::machine::detail {

StreamResult streamGrbl(const postproc::ParsedProgram& program, Transport& link, const planner::Machine& machine,
                        const postproc::ReadOptions& read, const StreamOptions& options);

}  // namespace caustic::machine::detail
