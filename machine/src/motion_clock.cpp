#include "caustic/machine/motion_clock.h"

#include "caustic/planner/estimate.h"

namespace caustic::machine {

MotionClock::MotionClock(planner::Machine machine, std::size_t window_moves)
    : machine_(std::move(machine)), window_moves_(std::max<std::size_t>(2, window_moves)) {}

void MotionClock::reset() {
    window_.clear();
    window_time_s_ = 0.0;
}

double MotionClock::windowTime() const {
    if (window_.empty()) return 0.0;
    planner::Toolpath path;
    path.park_mm = window_.front().from_mm;
    planner::ToolpathPass pass;
    const postproc::CanonicalMove& m = window_.front();
    const bool rapid = m.motion == postproc::Motion::Rapid;
    pass.feed_mm_s = rapid ? machine_.rapid_xy_mm_s : m.feed_mm_s;
    pass.plunge_feed_mm_s = pass.feed_mm_s;
    pass.rapid_mm_s = machine_.rapid_xy_mm_s;
    pass.moves.reserve(window_.size());
    for (const auto& w : window_)
        pass.moves.push_back({rapid ? planner::MoveKind::Rapid : planner::MoveKind::Cut, w.to_mm});
    path.passes.push_back(std::move(pass));
    return planner::estimateTime(path, machine_).time_s;
}

double MotionClock::add(const std::vector<postproc::CanonicalMove>& moves, std::size_t first) {
    double added = 0.0;
    for (std::size_t k = first; k < moves.size(); ++k) {
        const postproc::CanonicalMove& m = moves[k];
        if (!window_.empty()) {
            const auto& last = window_.back();
            const bool same = last.motion == m.motion &&
                              (m.motion == postproc::Motion::Rapid || last.feed_mm_s == m.feed_mm_s) &&
                              last.to_mm == m.from_mm;
            if (!same) reset();
        }
        if (m.motion == postproc::Motion::Feed && !(m.feed_mm_s > 0.0)) {
            reset();  // a feed move without a feed: the device would refuse it; no time
            continue;
        }
        window_.push_back(m);
        double before = window_time_s_;
        if (window_.size() > window_moves_) {
            window_.pop_front();
            // The estimate of the window without the new move, from its new start.
            window_.pop_back();
            before = windowTime();
            window_.push_back(m);
        }
        window_time_s_ = windowTime();
        added += std::max(0.0, window_time_s_ - before);
    }
    return added;
}

}  // namespace caustic::machine
