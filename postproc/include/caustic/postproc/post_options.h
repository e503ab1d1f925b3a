#pragma once
// What a post-processor needs to know: the machine (its resolution, the range
// of numbers its language takes, its speeds and spindle, from the machine file),
// where the tip may go in the toolpath's frame, and how to round.

#include "caustic/planner/machine.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"

namespace caustic::postproc {

struct PostOptions {
    // The mill: resolution_mm is the grid G-code coordinates are rounded to;
    // RML-1 coordinates are in steps of 1 / rml_steps_per_mm, each inside
    // [rml_min, rml_max]; feeds are clamped to max_feed_xy_mm_s (max_feed_z_mm_s
    // for plunges), with a warning; !RC codes and S words follow its spindle range.
    planner::Machine machine;
    // Where the tip may go, in the toolpath's frame (mm). Required: a program is
    // never written without one (see envelopeInWorkFrame). Every coordinate is
    // checked against it before it is written.
    planner::Box3 envelope_mm;
    double spindle_spinup_s = 2.0;  // dwell after the spindle starts, before the first feed move (s)
    // A bound on the slope of the compensated tip surface |grad z_tip| (dimensionless).
    // Rounding a point's XY moves the tip sideways by up to step/sqrt(2); its height
    // is raised by this bound times that shift before it rounds up, so that the
    // rounded point is never below the tip surface there. The dilation is no
    // steeper than the part's surface, so the part's steepest slope is a safe
    // value. A planner that puts its points on the machine grid makes the shift
    // (and the raise) 0.
    double xy_slope_bound = 1.0;
    // One-sided merging of collinear cut points, after rounding (mm): a point is
    // dropped when the straight cut that replaces it is above it by at most this,
    // never below. 0 drops only points exactly on the line in machine units.
    double merge_tolerance_mm = 0.0;
    bool merge_collinear = true;  // false: every point of the toolpath is written (after rounding)
    // RML-1: a newline after each ';' (readable, one command per line; costs a byte
    // per command on the link). G-code always ends its blocks with a newline.
    bool newline_after_command = true;
    // G-code: comments naming the machine, the tool and each pass.
    bool comments = true;
};

// The machine's envelope (its table frame: 0..envelope, z = 0 the lowest tip
// position) in the toolpath's frame, whose origin is the work origin: the
// stock's lower-left corner on its top face (planner/stock.h).
planner::Box3 envelopeInWorkFrame(const planner::Machine& machine, const planner::Stock& stock);

}  // namespace caustic::postproc
