#pragma once
// A job of several programs, one per tool (`caustic post` of a plan that changes
// tools): `-o job.rml` writes job.1.rml, job.2.rml (each a complete program with
// its own sidecar, program_io.h) and, last, the job sidecar job.job.json:
//
//   {"format": "caustic-job 1", "language": "rml" | "gcode", "machine",
//    "touch_off_mm": [x, y, z],            where every tool sets its Z origin (work frame)
//    "estimated_s",                        the programs' times; the changes are not timed
//    "programs": [{"file", "tool", "passes": [names], "bytes", "estimated_s",
//                  "before": "what the operator does before it" (from the second on)}]}
//
// Its presence means the job is complete (it is written after the programs).
// The EGX-600 and grbl have no tool changer: between two programs the operator
// swaps the cutter and sets the new one's Z origin on the uncut top face at the
// touch-off point, the point the first tool was set at.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "caustic/planner/toolpath.h"
#include "caustic/postproc/program.h"

namespace caustic::postproc {

struct JobProgram {
    std::string file;                 // its name, beside the job sidecar ("job.1.rml")
    std::string tool;                 // the tool that cuts it
    std::vector<std::string> passes;  // its passes' names
    std::uint64_t bytes = 0;
    double estimated_s = 0.0;
};

struct Job {
    Language language = Language::Rml1;
    std::string machine;
    planner::Point3 touch_off_mm;      // work frame: from the stock's lower-left corner, z = 0 its top face
    std::vector<JobProgram> programs;  // in order; at least two
    double estimated_s = 0.0;          // the programs' sum (the tool changes are the operator's, not timed)
};

// job.rml -> job.job.json; job.rml -> job.2.rml for k = 1 (0-based).
std::filesystem::path jobPath(const std::filesystem::path& output);
std::filesystem::path jobProgramPath(const std::filesystem::path& output, std::size_t k);
// Whether a path names a job sidecar (*.job.json).
bool isJobPath(const std::filesystem::path& path);
// The job sidecar a program belongs to, if it is one of a job's programs (job.K.rml
// with job.job.json beside it listing it); throws InputError if that sidecar is malformed.
std::optional<std::filesystem::path> jobOfProgram(const std::filesystem::path& program);

// What a command given `path` works on: a job, given as its sidecar or as its first
// program (the whole job, in order), or nothing for a program of its own. A later
// program of a job alone is refused (InputError): it would skip the tool change.
struct JobFiles {
    std::filesystem::path path;  // the job sidecar
    Job job;
    std::vector<std::filesystem::path> programs;  // beside it, in order
};
std::optional<JobFiles> jobOf(const std::filesystem::path& path);

// What the operator must do before program k (k >= 1): swap the cutter, set Z at the touch-off point.
std::string changeInstruction(const Job& job, std::size_t k);

// The job sidecar's text; writeJobFile writes it atomically.
std::string jobFileText(const Job& job);
void writeJobFile(const std::filesystem::path& path, const Job& job);
// Parses and checks it (at least two programs, file names without a directory,
// the touch-off point, finite times); throws InputError naming `name`.
Job parseJobFile(std::string_view text, const std::string& name);
// The same for a file; throws InputError naming the file.
Job readJobFile(const std::filesystem::path& path);

}  // namespace caustic::postproc
