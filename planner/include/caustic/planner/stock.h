#pragma once
// The stock block, its place on the mill's table, the work origin, and the
// part's place in the stock. Values come from a stock file
// (configs/stock/*.toml, read by apps/cli/machine_config.h).
//
// Frames: the table frame is the machine's own (0..envelope, z = 0 on the table
// top). The machine frame of the toolpaths (docs/architecture.md) is the table frame
// shifted so that its origin is the work origin, which is the stock's
// lower-left corner on its top face: the stock occupies
// [0, size_x] x [0, size_y] x [-thickness, 0] in it, its floor at z = -thickness.

#include <string>

namespace caustic::planner {

struct Stock {
    std::string name = "PMMA 100 x 100 x 10";
    std::string material = "PMMA";
    double size_x_mm = 100.0;    // extent along the machine's X (mm)
    double size_y_mm = 100.0;    // extent along the machine's Y (mm)
    double thickness_mm = 10.0;  // from the table to the top face (mm)
    double table_x_mm = 100.0;   // the stock's lower-left corner on the table, machine X (mm)
    double table_y_mm = 100.0;   // the stock's lower-left corner on the table, machine Y (mm)
    double table_z_mm = 0.0;     // the stock's bottom above the lowest tip position, e.g. a spoil board (mm)
};

// Throws InputError naming `what` for sizes or thickness <= 0, a negative
// table position, or a stock that does not fit in the machine's envelope.
struct Machine;
void validate(const Stock& stock, const Machine& machine, const std::string& what);

}  // namespace caustic::planner
