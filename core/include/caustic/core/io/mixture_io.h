#pragma once
// The Gaussian mixture's JSON file (docs/architecture.md "Files"):
// {"width_mm", "height_mm", "gaussians": [{"weight", "mean_mm": [x, y],
//  "cov_mm2": [[a, b], [b, c]]}], "log_likelihood": [...], "timing_s": {...}, ...}

#include <filesystem>
#include <nlohmann/json.hpp>

#include "caustic/core/decomposition/decompose.h"
#include "caustic/core/decomposition/gaussian_mixture.h"

namespace caustic {

nlohmann::json mixtureToJson(const GaussianMixture& mixture);

// `source` names the file in error messages. Throws InputError for a missing
// field, a non-finite number, a weight <= 0 or a covariance that is not
// symmetric positive definite.
GaussianMixture mixtureFromJson(const nlohmann::json& json, const std::string& source);

// The mixture plus what the decomposition measured: per-iteration
// log-likelihood and orphans, CCVT facts and timings.
nlohmann::json decompositionToJson(const Decomposition& decomposition, const DecomposeOptions& options);

GaussianMixture readMixture(const std::filesystem::path& path);

// Writes `json` atomically, pretty-printed.
void writeJson(const std::filesystem::path& path, const nlohmann::json& json);

}  // namespace caustic
