#pragma once
// The page of a run (index.html): what was designed, milled and checked, built
// from the run's typed outcome; and the checks it shows.

#include <string>
#include <vector>

#include "caustic/report/html_report.h"

namespace caustic::pipeline {

struct RunOutcome;

// One row of the checks table: what was checked, whether it passed, and the figures.
struct RunCheck {
    std::string name;
    bool pass = true;
    std::string detail;
};

std::vector<RunCheck> runChecks(const RunOutcome& outcome);

// The page; its pictures are the run directory's (design/, plan/, report/).
report::HtmlReport runReportPage(const RunOutcome& outcome);

}  // namespace caustic::pipeline
