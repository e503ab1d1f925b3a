#pragma once
// The steps of a run, timed: "[3/9] post" on the log as each begins and ends,
// with the seconds and the peak memory so far.

#include <chrono>
#include <string>
#include <vector>

namespace caustic::pipeline {

struct StepTime {
    std::string name;
    double seconds = 0.0;
    double peak_rss_mb = 0.0;  // of the process, by the step's end
};

class StepClock {
  public:
    explicit StepClock(int total);
    void begin(const std::string& name);
    void end();
    const std::vector<StepTime>& steps() const { return steps_; }
    double elapsedS() const;  // since the clock was made

  private:
    int total_, index_ = 0;
    std::string name_;
    std::chrono::steady_clock::time_point created_, start_;
    std::vector<StepTime> steps_;
};

// The process's peak resident memory so far (MB).
double peakRssMb();

}  // namespace caustic::pipeline
