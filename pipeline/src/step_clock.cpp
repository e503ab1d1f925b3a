#include "caustic/pipeline/step_clock.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>

namespace caustic::pipeline {

double peakRssMb() {
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024.0;  // kB on Linux
}

StepClock::StepClock(int total) : total_(total), created_(std::chrono::steady_clock::now()) {}

void StepClock::begin(const std::string& name) {
    name_ = name;
    ++index_;
    spdlog::info("[{}/{}] {}", index_, total_, name);
    start_ = std::chrono::steady_clock::now();
}

void StepClock::end() {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    steps_.push_back({name_, s, peakRssMb()});
    spdlog::info("[{}/{}] {}: {:.1f} s", index_, total_, name_, s);
}

double StepClock::elapsedS() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - created_).count();
}

}  // namespace caustic::pipeline
