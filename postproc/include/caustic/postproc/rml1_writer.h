#pragma once
// The RML-1 post-processor for the Roland EGX-600 (docs/machining.md).
//
// What it writes: ";;^IN;" (clear and initialise), "!MC0;" (spindle off), "PA;",
// "!PZ h,h;" (both pen heights at the first pass's safe height h), "!VZ v;" (the Z
// speed of PU/PD), "PU;" (raise to h where the tool is: its XY is not known yet;
// that a bare PU raises the EGX-600's tool to the !PZ up height is the RML-1
// guideline's pen-up, unverified on the machine). Each pass: a raise to its
// safe height if below it, the rapid (V at the pass's rapid speed) to its start,
// "!RC n;!MC1;W ms;" (spindle code, on, spin-up dwell) before its first feed move,
// then Z x,y,z moves with V switched between the plunge feed, the cutting feed
// and the rapid speed. At the end: a raise to safe height, "!MC0;", and the park
// move (up first, then across), raised to at least the highest safe height.
// RML-1 has no rapid of its own for 3D moves: rapids are Z moves at the pass's
// rapid speed (V), clamped to the machine's rapid limits. Dwell is W (ms).
// Coordinates in steps of 1 / machine.rml_steps_per_mm, each checked against the
// parameter range and the envelope before it is written.

#include "caustic/planner/toolpath.h"
#include "caustic/postproc/post_options.h"
#include "caustic/postproc/program.h"

namespace caustic::postproc {

// Throws InputError naming the pass, the move and the value when a coordinate is
// outside the parameter range or the envelope, or the toolpath is malformed.
Program writeRml1(const planner::Toolpath& path, const PostOptions& options);

}  // namespace caustic::postproc
