#include "caustic/machine/device.h"

namespace caustic::machine {

planner::SweptFaceStats milledFace(const std::vector<postproc::CanonicalMove>& moves, const planner::Tool& tool,
                                   const planner::NodeGrid& grid, const planner::SweptFaceOptions& options,
                                   const planner::FaceTileSink& sink) {
    std::vector<planner::TipSegment> segments;
    segments.reserve(moves.size());
    for (const postproc::CanonicalMove& m : moves) segments.push_back({m.from_mm, m.to_mm});
    return planner::sweepFace(segments, tool, grid, options, sink);
}

}  // namespace caustic::machine
