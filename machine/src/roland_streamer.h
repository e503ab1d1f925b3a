#pragma once
// The Roland RML-1 half of the streamer (streamer.h describes it); internal.

#include "caustic/machine/streamer.h"

namespace caustic::machine::detail {

StreamResult streamRoland(const postproc::ParsedProgram& program, Transport& link, const planner::Machine& machine,
                          const postproc::ReadOptions& read, const StreamOptions& options);

}  // namespace caustic::machine::detail
