#pragma once
// The toolpath file (.ctp): the project's own, a line-oriented text format,
// written atomically and read back exactly (numbers are the shortest decimal
// that reads back to the same double).
//
//   caustic-toolpath 1
//   machine <name to the end of the line>
//   tool <name to the end of the line>
//   park <x> <y> <z>
//   pass <name to the end of the line>
//   tool <name to the end of the line>   (optional: the pass's own tool, when not the toolpath's)
//   axis <x|y>
//   stepover_mm <v>
//   feed_mm_s <v>
//   plunge_feed_mm_s <v>
//   rapid_mm_s <v>
//   spindle_rpm <v>
//   safe_z_mm <v>
//   layers <n> [<z_1> <first_move_1> ... <z_n> <first_move_n>]
//   moves <count>
//   R|P|C <x> <y> <z>        (count lines: Rapid, Plunge, Cut; machine frame, mm)
//   end                      (closes the pass; further passes follow)
//
// Lines starting with '#' are comments. Names cannot hold a line break.

#include <filesystem>
#include <string>

#include "caustic/planner/toolpath.h"

namespace caustic::planner {

std::string formatToolpath(const Toolpath& path);
// Throws InputError naming `what` and the line for anything malformed.
Toolpath parseToolpath(const std::string& text, const std::string& what);

void writeToolpath(const std::filesystem::path& file, const Toolpath& path);
Toolpath readToolpath(const std::filesystem::path& file);

}  // namespace caustic::planner
