#pragma once
// `caustic post PLANDIR -o job.rml|job.nc [--format rml|gcode --machine F --stock F ...]`:
// the plan's toolpaths (PLANDIR/plan.json lists them, in order) as one machine
// program, RML-1 or G-code, with its sidecar job.rml.json (postproc/program_io.h).
// The envelope comes from the machine file and the stock's place on the table
// (plan.json's, unless --stock is given). Everything is checked before anything
// is written; a coordinate outside the envelope or the RML-1 range writes nothing.
// A plan that changes tools (a roughing end mill, then the engraving cutter) is
// posted as a job: one complete program per tool, job.1.rml, job.2.rml, and the
// job sidecar job.job.json listing them with the tool change between them
// (postproc/job_io.h). A single-tool plan is one program, as it always was.
// A lattice fine pass's band is measured on the program as read back against the
// compensated path, recomputed from the design surface plan.json names and checked
// against its digests (pipeline/plan_files.h PlanPath), and recorded in the sidecar:
// cutting below the band is a warning (exit 0), a surface that is not the planned one
// is bad input (exit 2), an older plan without the record posts unchecked with a warning.

#include <filesystem>
#include <optional>
#include <string>

#include "caustic/pipeline/mill.h"

namespace CLI {
class App;  // CLI/CLI.hpp, included where the flags are declared
}  // namespace CLI

namespace caustic::cli {

struct PostCommand {
    std::filesystem::path plan_dir;
    std::filesystem::path output;                  // job.rml or job.nc
    std::optional<std::string> format;             // rml | gcode; default: from the output's extension
    std::optional<std::filesystem::path> machine;  // default: the built-in EGX-600
    std::optional<std::filesystem::path> stock;    // default: the stock plan.json records
    pipeline::PostOptions options;                 // merge tolerance, slope bound, spin-up, compact
    std::optional<std::filesystem::path> surface;  // the design surface; default: the one plan.json names
    bool no_band_check = false;                    // skip measuring the lattice fine pass's band
};

void addPostCommand(CLI::App& app, PostCommand& command, bool& selected);
void runPost(const PostCommand& command);

}  // namespace caustic::cli
