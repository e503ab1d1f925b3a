#pragma once
// How the pipeline's long stages tell the caller how far they got, without
// knowing who listens (apps/cli draws a bar on a terminal; nothing by default).

#include <functional>
#include <string_view>

#include "caustic/core/util/progress.h"

namespace caustic::pipeline {

struct ProgressSink {
    // `detail` follows the bar ("412/9000 done, ETA 1:02:03"); may be empty.
    std::function<void(std::string_view stage, double fraction, std::string_view detail)> update;
    std::function<void()> finish;  // a stage ended: clear the line before anything is printed

    void report(std::string_view stage, double fraction, std::string_view detail = {}) const {
        if (update) update(stage, fraction, detail);
    }
    void done() const {
        if (finish) finish();
    }
    // A callback for core's and planner's long steps.
    Progress callback() const {
        return [this](std::string_view stage, double fraction) { report(stage, fraction); };
    }
};

}  // namespace caustic::pipeline
