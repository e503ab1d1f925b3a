#pragma once
// How long a toolpath runs: a trapezoidal velocity model, the one grbl's
// planner uses. Every move runs at its nominal speed (the pass's feed, plunge
// feed or rapid speed, capped by the machine's per-axis limits), accelerating
// and decelerating at the machine's acceleration; at a junction the speed is
// limited by the junction deviation delta and the angle theta between the
// moves, v^2 = a delta sin(theta/2) / (1 - sin(theta/2)); every pass starts and
// ends at rest. The EGX-600's acceleration and cornering are unverified:
// calibrateEstimate fits a factor on both from a measured run.
//
// The link: each move is one RML-1 `Z x,y,z;` command, whose length comes from
// its coordinates in steps (about 19 bytes), unless a fixed count is given.

#include <cstddef>
#include <string>
#include <vector>

#include "caustic/planner/machine.h"
#include "caustic/planner/toolpath.h"

namespace caustic::planner {

struct EstimateOptions {
    double acceleration_scale =
        1.0;                        // factor on the machine's acceleration (and so on its cornering speeds); calibrated
    double bytes_per_move = 0.0;    // bytes a move takes on the link; 0: the length of its RML-1 Z command
    std::size_t window_moves = 64;  // moves per window for the peak link rate and the link-limited time
};

struct PassEstimate {
    std::string name;
    std::size_t moves = 0;
    double time_s = 0.0;             // motion time, trapezoidal model (s)
    double distance_mm = 0.0;        // all moves (mm)
    double cut_mm = 0.0;             // Cut and Plunge moves (mm)
    double rapid_mm = 0.0;           // Rapid moves (mm)
    double cut_time_s = 0.0;         // time spent in Cut and Plunge moves (s)
    double bytes = 0.0;              // program bytes of its moves
    double link_bytes_s = 0.0;       // average link rate the pass needs at its feed: bytes / time (B/s)
    double peak_link_bytes_s = 0.0;  // the highest rate over any window of window_moves moves (B/s)
    double link_limited_time_s =
        0.0;  // time with the link's capacity: per window, the longer of motion and transfer (s)
};

struct TimeEstimate {
    std::vector<PassEstimate> passes;
    double time_s = 0.0;
    double distance_mm = 0.0;
    double cut_mm = 0.0;
    double link_limited_time_s = 0.0;
    double link_capacity_bytes_s = 0.0;  // what the machine's link carries (B/s)
};

// From the toolpath's park position through every pass.
TimeEstimate estimateTime(const Toolpath& path, const Machine& machine, const EstimateOptions& options = {});

// The time of one straight move from speed v0 to v1 over length L with cruise
// speed vmax and acceleration a (v0, v1 <= vmax, reachable): the trapezoid.
double trapezoidTimeS(double length_mm, double v0_mm_s, double v1_mm_s, double vmax_mm_s, double a_mm_s2);

// Bytes of the RML-1 command `Z x,y,z;` for a point, in the machine's steps.
std::size_t rmlMoveBytes(const Point3& p, const Machine& machine);

// Fits EstimateOptions::acceleration_scale so the estimate equals a measured
// total time (bisection on the scale; the time falls as the scale grows).
struct Calibration {
    double acceleration_scale = 1.0;
    double acceleration_mm_s2 = 0.0;  // the machine's acceleration times the scale: write it into the machine file
    double estimated_s = 0.0;         // the estimate at the fitted scale
    bool exact = false;  // false: the measured time is outside what any scale in [1e-3, 1e3] gives; the nearest end
};
Calibration calibrateEstimate(const Toolpath& path, const Machine& machine, double measured_s,
                              const EstimateOptions& options = {});

}  // namespace caustic::planner
