#pragma once
// The pipeline's figures as JSON, for the files it writes.

#include <cmath>
#include <nlohmann/json.hpp>

#include "caustic/core/simulation/metrics.h"

namespace caustic::pipeline {

// JSON has no infinity: a perfect match's PSNR is written as null.
inline nlohmann::json finiteOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

inline nlohmann::json comparisonJson(const ImageComparison& c) {
    return {{"psnr_db", finiteOrNull(c.psnr_db)}, {"ssim", c.ssim}};
}

}  // namespace caustic::pipeline
