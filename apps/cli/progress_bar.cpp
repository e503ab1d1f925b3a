#include "cli/progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace caustic::cli {

ProgressBar::ProgressBar(bool enabled) : enabled_(enabled && ::isatty(STDERR_FILENO)) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(std::string_view stage, double fraction, std::string_view detail) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (stage != stage_) {
        stage_ = stage;
        stage_start_ = now;
        last_permille_ = -1;
    }
    const int permille = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * 1000.0);
    // Redraw at most 20 times a second, and always at the end of a stage.
    if ((permille == last_permille_ && detail == detail_) ||
        (permille < 1000 && now - last_draw_ < std::chrono::milliseconds(50)))
        return;
    detail_ = detail;
    last_permille_ = permille;
    last_draw_ = now;
    constexpr int kWidth = 30;
    const int filled = permille * kWidth / 1000;
    const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r%-10.10s [%s] %5.1f%%  %6.1f s%s%-.40s", stage_.c_str(), bar.c_str(), permille / 10.0,
                 elapsed, detail_.empty() ? "" : "  ", detail_.c_str());
    std::fflush(stderr);
    drawn_ = true;
}

void ProgressBar::finish() {
    if (!drawn_) return;
    std::fprintf(stderr, "\r%-110s\r", "");
    std::fflush(stderr);
    drawn_ = false;
}

}  // namespace caustic::cli
