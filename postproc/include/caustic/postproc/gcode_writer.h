#pragma once
// The G-code post-processor, grbl dialect, readable by LinuxCNC (docs/machining.md).
//
// What it writes: "G21 G90 G94" (mm, absolute, feed per minute), "G17", "M5",
// "G0 Z h" (raise to the first pass's safe height). Each pass: a comment naming
// it, a raise if below its safe height, "G0 X Y" to its start, "S rpm M3" and
// "G4 P s" (spin-up) before its first feed move, "G1 ... F mm/min" moves (F only
// when it changes, unchanged axes omitted), G0 for rapids. At the end:
// "G0 Z safe", "M5", the park move (up first, then across) and "M2".
// Coordinates on the grid of machine.resolution_mm, checked against the envelope.

#include "caustic/planner/toolpath.h"
#include "caustic/postproc/post_options.h"
#include "caustic/postproc/program.h"

namespace caustic::postproc {

// Throws InputError naming the pass, the move and the value when a coordinate is
// outside the envelope, or the toolpath is malformed.
Program writeGcode(const planner::Toolpath& path, const PostOptions& options);

}  // namespace caustic::postproc
