#pragma once
// A program on disk: its bytes (job.rml, job.nc), exactly as they are sent, and
// beside them a JSON sidecar (job.rml.json) with what the bytes cannot say in
// RML-1: which commands belong to which pass, the speeds as written, the
// machine, the tool, the quantisation report and the time estimate.
//
//   {"format": "caustic-program 1", "language": "rml" | "gcode", "machine", "tool",
//    "bytes", "commands", "estimated_s",
//    "passes": [{"name", "first_command", "end_command", "commands", "bytes", "feed_mm_s",
//                "plunge_feed_mm_s", "rapid_mm_s", "spindle_rpm", "safe_z_mm", "estimated_s",
//                "band"?: {"band_above_um", "band_below_um", "max_above_um", "max_below_um",
//                          "line_mm", "outside_band_mm", "moves"}}],
//    "quantisation": {"max_xy_error_mm", "max_z_raise_mm", "mean_z_raise_mm", "points", "merged_points"}}
// A pass's "commands" and "bytes" are its share of the program (derived, not read back);
// "band" is the lattice fine pass's band as the post measured it on the program read
// back (ProgramPass::band, band_check.h): the largest deviation above and below the
// compensated tip path, the line length measured and the length outside the band.

#include <filesystem>

#include "caustic/postproc/program.h"

namespace caustic::postproc {

// `program` + ".json"
std::filesystem::path metadataPath(const std::filesystem::path& program);

// Writes the bytes, then the sidecar, each atomically.
void writeProgramFiles(const std::filesystem::path& path, const Program& program);

// Reads the sidecar of `path` into `program` (whose text and commands are
// parsed already): passes, machine, tool, estimate, quantisation. Returns false
// if there is none. Throws InputError naming the sidecar if it is malformed or
// does not describe these bytes (another length or command count).
bool readProgramMetadata(const std::filesystem::path& path, Program& program);

}  // namespace caustic::postproc
