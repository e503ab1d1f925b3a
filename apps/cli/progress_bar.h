#pragma once
// A one-line progress bar on stderr, drawn only when stderr is a terminal.

#include <chrono>
#include <string>
#include <string_view>

#include "caustic/core/util/progress.h"
#include "caustic/pipeline/progress.h"

namespace caustic::cli {

class ProgressBar {
  public:
    explicit ProgressBar(bool enabled);
    ~ProgressBar();
    ProgressBar(const ProgressBar&) = delete;
    ProgressBar& operator=(const ProgressBar&) = delete;

    // `detail` goes after the bar ("412/9000 done, ETA 1:02:03"); a new detail alone redraws.
    void update(std::string_view stage, double fraction, std::string_view detail = {});
    // Clears the line; call before printing anything else.
    void finish();
    // A callback for core's long steps.
    Progress callback() {
        return [this](std::string_view stage, double f) { update(stage, f); };
    }
    // The same for the pipeline's stages (this bar must outlive it).
    pipeline::ProgressSink sink() {
        return {[this](std::string_view stage, double f, std::string_view detail) { update(stage, f, detail); },
                [this] { finish(); }};
    }

  private:
    bool enabled_;
    bool drawn_ = false;
    std::string stage_;
    std::string detail_;
    int last_permille_ = -1;
    std::chrono::steady_clock::time_point stage_start_;
    std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace caustic::cli
