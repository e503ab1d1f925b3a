#pragma once
// The files of a run's report step: its pictures and plots, and the stock file
// of a thicker block.

#include <filesystem>
#include <string>

#include "caustic/pipeline/run.h"
#include "caustic/planner/stock.h"

namespace caustic::pipeline {

// report/target.png, relief.png, milled-relief.png, heightmap.png,
// heightmap-scale.svg, anneal.svg, em.svg, focus.svg.
void writeRunPictures(const std::filesystem::path& dir, const RunOutcome& outcome);

// A stock file readable by readStock (configs/stock/ format), `why` in its comment.
std::string stockToml(const planner::Stock& stock, const std::string& why);

}  // namespace caustic::pipeline
