#pragma once
// Job files (TOML, configs/jobs/): the settings of a run, with units in comments.

#include <filesystem>

#include "caustic/core/decompose.h"

namespace caustic::cli {

// Reads the [target] and [decompose] tables of a job file over `options`:
// keys present replace the values given, keys absent leave them. Throws
// InputError naming the file for a syntax error, an unknown key (a typo must not
// pass silently), or a value of the wrong type or out of range.
void applyJobFile(const std::filesystem::path& path, DecomposeOptions& options);

}  // namespace caustic::cli
