#pragma once
// `caustic post PLANDIR -o job.rml|job.nc [--format rml|gcode --machine F --stock F ...]`:
// the plan's toolpaths (PLANDIR/plan.json lists them, in order) as one machine
// program, RML-1 or G-code, with its sidecar job.rml.json (postproc/program_io.h).
// The envelope comes from the machine file and the stock's place on the table
// (plan.json's, unless --stock is given). Everything is checked before anything
// is written; a coordinate outside the envelope or the RML-1 range writes nothing.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <optional>
#include <string>

#include "caustic/planner/machine.h"
#include "caustic/planner/stock.h"
#include "caustic/planner/toolpath.h"
#include "caustic/postproc/program.h"
#include "caustic/postproc/program_estimate.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::cli {

struct PostCommand {
    std::filesystem::path plan_dir;
    std::filesystem::path output;                  // job.rml or job.nc
    std::optional<std::string> format;             // rml | gcode; default: from the output's extension
    std::optional<std::filesystem::path> machine;  // default: the built-in EGX-600
    std::optional<std::filesystem::path> stock;    // default: the stock plan.json records
    double merge_tolerance_mm = 0.0;               // one-sided merge of collinear cut points (mm)
    double xy_slope_bound = 1.0;                   // |grad z_tip| bound for the XY-rounding lift
    double spinup_s = 2.0;                         // dwell after the spindle starts (s)
    bool compact = false;                          // RML-1: no newline after each ';'
};

void addPostCommand(CLI::App& app, PostCommand& command, bool& selected);
void runPost(const PostCommand& command);

// runPost's work: the program of a toolpath (the settings from `command`: merge
// tolerance, slope bound, spin-up, compact), read back as the machine would
// read it and timed pass by pass.
struct PostedProgram {
    postproc::Program program;        // with its passes' estimates filled in
    postproc::ParsedProgram parsed;   // the program as read back
    postproc::ProgramEstimate estimate;
};
PostedProgram postToolpath(const planner::Toolpath& toolpath, const planner::Machine& machine,
                           const planner::Stock& stock, postproc::Language language, const PostCommand& command);
// Writes the program and its sidecar and logs what they hold.
void writePostedProgram(const std::filesystem::path& path, const PostedProgram& posted);

}  // namespace caustic::cli
