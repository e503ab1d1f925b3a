#pragma once
// A toolpath: the positions of the cutter's tip, pass by pass, in the machine
// frame (docs/frames-and-units.md: X right, Y away from the operator, Z up,
// origin at the job's work origin), in millimetres. The post-processors turn it
// into a machine program; the material-removal simulation sweeps it through a
// stock heightmap.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace caustic::planner {

struct Point3 {
    double x_mm = 0.0;
    double y_mm = 0.0;
    double z_mm = 0.0;
    friend bool operator==(const Point3&, const Point3&) = default;
};

enum class MoveKind : std::uint8_t {
    Rapid,   // positioning above the stock at the pass's rapid speed; never cuts
    Plunge,  // a feed move that may enter material downwards, at the plunge feed
    Cut,     // a feed move at the cutting feed
};

// A straight move of the tip from the previous move's end to `to`.
struct ToolpathMove {
    MoveKind kind = MoveKind::Cut;
    Point3 to;
    friend bool operator==(const ToolpathMove&, const ToolpathMove&) = default;
};

// One pass (draft or fine): its moves and the speeds they run at. A pass
// starts and ends at safe_z_mm; its first move is a Rapid.
struct ToolpathPass {
    std::string name;               // "rough", "draft", "rest" or "fine"
    std::string tool;               // the tool that cuts it (its file's name); empty: the toolpath's tool
    char raster_axis = 'x';         // the axis the raster lines run along: 'x' or 'y'
    double stepover_mm = 0.02;      // spacing of the raster lines (mm)
    double feed_mm_s = 5.0;         // cutting feed (mm/s)
    double plunge_feed_mm_s = 2.0;  // feed for Plunge moves (mm/s)
    double rapid_mm_s = 50.0;       // speed of Rapid moves (mm/s)
    double spindle_rpm = 20000.0;   // spindle speed during the pass (rev/min)
    double safe_z_mm = 5.0;         // retract height, clear of the stock and its clamps (mm)
    std::vector<ToolpathMove> moves;
    std::vector<double> layer_z_mm;  // a layered pass (the draft): each layer's level, top down (mm); empty otherwise
    std::vector<std::size_t> layer_first_move;  // with layer_z_mm: the index in `moves` where each layer begins
};

struct Toolpath {
    std::string machine;  // the machine file's name, e.g. "Roland EGX-600"
    std::string tool;     // the tool file's name, e.g. "C2-171-010K": the one that cuts every pass without its own
    Point3 park_mm;       // where the job leaves the tool when it ends (raised)
    std::vector<ToolpathPass> passes;
};

// The tool that cuts a pass: its own, or the toolpath's.
const std::string& passTool(const Toolpath& path, const ToolpathPass& pass);

// The passes in runs cut by one tool, in order: between two runs the operator changes the tool.
struct ToolRun {
    std::string tool;
    std::size_t first_pass = 0, end_pass = 0;  // passes [first_pass, end_pass)
};
std::vector<ToolRun> toolRuns(const Toolpath& path);

// A run's passes as a toolpath of their own (its tool the toolpath's, park and machine the same).
Toolpath runToolpath(const Toolpath& path, const ToolRun& run);

// Length of the path a pass's tip travels from `from`, over all its moves (mm);
// and the part of it that is Cut or Plunge.
struct PathLength {
    double total_mm = 0.0;
    double feed_mm = 0.0;  // Cut + Plunge
};
PathLength passLength(const ToolpathPass& pass, const Point3& from);

// The axis-aligned box of every point a toolpath visits (its moves' ends;
// the straight segments between them stay inside it).
struct Box3 {
    Point3 lo, hi;
    bool empty = true;
};
Box3 toolpathBounds(const Toolpath& path);

}  // namespace caustic::planner
