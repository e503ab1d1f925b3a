#include "caustic/postproc/program_estimate.h"

#include <algorithm>
#include <cmath>

namespace caustic::postproc {
namespace {

using planner::MoveKind;

struct Range {
    std::string name;
    std::size_t first = 0, end = 0;  // commands
    const ProgramPass* pass = nullptr;
};

MoveKind kindOf(const CanonicalMove& m, const ProgramPass* pass, double step) {
    if (m.motion == Motion::Rapid || !m.spindle_on) return MoveKind::Rapid;  // nothing cuts without the spindle
    const bool vertical = m.to_mm.x_mm == m.from_mm.x_mm && m.to_mm.y_mm == m.from_mm.y_mm;
    if (vertical && m.to_mm.z_mm > m.from_mm.z_mm) return MoveKind::Rapid;  // a retract cuts nothing
    // At the pass's rapid speed, above its safe height.
    if (pass && pass->rapid_mm_s > 0.0 && std::abs(m.feed_mm_s - pass->rapid_mm_s) < 1e-9 &&
        std::min(m.from_mm.z_mm, m.to_mm.z_mm) >= pass->safe_z_mm - 0.5 * step)
        return MoveKind::Rapid;
    if (vertical && m.to_mm.z_mm < m.from_mm.z_mm) return MoveKind::Plunge;
    return MoveKind::Cut;
}

}  // namespace

ProgramEstimate estimateProgram(const ParsedProgram& parsed, const planner::Machine& machine,
                                const planner::EstimateOptions& options) {
    const Program& prog = parsed.program;
    ProgramEstimate out;
    out.link_capacity_bytes_s = planner::linkBytesPerSecond(machine);
    const double step = 1.0 / static_cast<double>(machine.rml_steps_per_mm);

    std::vector<Range> ranges;
    if (prog.passes.empty()) {
        ranges.push_back({"program", 0, prog.commands.size(), nullptr});
    } else {
        for (const ProgramPass& p : prog.passes) ranges.push_back({p.name, p.first_command, p.end_command, &p});
    }
    // Which range each command is in; the rest is "outside".
    std::vector<std::int32_t> range_of(prog.commands.size(), -1);
    for (std::size_t r = 0; r < ranges.size(); ++r)
        for (std::size_t i = ranges[r].first; i < std::min(ranges[r].end, prog.commands.size()); ++i)
            range_of[i] = static_cast<std::int32_t>(r);
    const bool any_outside = std::find(range_of.begin(), range_of.end(), -1) != range_of.end();
    if (any_outside) ranges.push_back({"(outside passes)", 0, 0, nullptr});
    const std::int32_t outside = static_cast<std::int32_t>(ranges.size()) - 1;

    std::vector<ProgramPassEstimate> est(ranges.size());
    std::vector<std::vector<const CanonicalMove*>> moves(ranges.size());
    for (std::size_t i = 0; i < prog.commands.size(); ++i) {
        const std::int32_t r = range_of[i] >= 0 ? range_of[i] : outside;
        est[r].commands += 1;
        est[r].bytes += prog.commands[i].length;
    }
    for (const CanonicalMove& m : parsed.moves) {
        const std::int32_t r = range_of[m.command] >= 0 ? range_of[m.command] : outside;
        moves[r].push_back(&m);
    }

    for (std::size_t r = 0; r < ranges.size(); ++r) {
        ProgramPassEstimate& e = est[r];
        e.name = ranges[r].name;
        e.moves = moves[r].size();
        if (moves[r].empty()) continue;
        // Runs of one kind at one speed, each a planner pass, in chains of
        // contiguous moves (the prologue and epilogue are apart), each a toolpath.
        planner::EstimateOptions o = options;
        o.bytes_per_move = e.bytes / static_cast<double>(e.moves);
        planner::Toolpath path;
        auto flush = [&] {
            if (path.passes.empty()) return;
            const planner::TimeEstimate t = planner::estimateTime(path, machine, o);
            for (const planner::PassEstimate& p : t.passes) {
                e.time_s += p.time_s;
                e.distance_mm += p.distance_mm;
                e.cut_mm += p.cut_mm;
                e.rapid_mm += p.rapid_mm;
                e.link_limited_time_s += p.link_limited_time_s;
                e.peak_link_bytes_s = std::max(e.peak_link_bytes_s, p.peak_link_bytes_s);
            }
            path.passes.clear();
        };
        MoveKind run_kind = MoveKind::Cut;
        double run_feed = -1.0;
        for (const CanonicalMove* m : moves[r]) {
            const MoveKind k = kindOf(*m, ranges[r].pass, step);
            if (!path.passes.empty() && !(path.passes.back().moves.back().to == m->from_mm)) flush();
            if (path.passes.empty()) path.park_mm = m->from_mm;
            if (path.passes.empty() || k != run_kind || m->feed_mm_s != run_feed) {
                planner::ToolpathPass p;
                p.name = e.name;
                p.feed_mm_s = p.plunge_feed_mm_s = m->feed_mm_s > 0.0 ? m->feed_mm_s : machine.max_feed_xy_mm_s;
                p.rapid_mm_s = m->motion == Motion::Rapid ? 0.0 : m->feed_mm_s;  // 0: the machine's rapid speed
                path.passes.push_back(std::move(p));
                run_kind = k;
                run_feed = m->feed_mm_s;
            }
            path.passes.back().moves.push_back({k, m->to_mm});
        }
        flush();
    }
    for (const auto& [command, seconds] : parsed.dwells) {
        const std::int32_t r = range_of[command] >= 0 ? range_of[command] : outside;
        est[r].time_s += seconds;
        est[r].link_limited_time_s += seconds;
    }
    for (ProgramPassEstimate& e : est) {
        if (e.time_s > 0.0) e.link_bytes_s = e.bytes / e.time_s;
        // Commands without motion (setup, dwell) still cross the link.
        if (e.link_limited_time_s < e.bytes / out.link_capacity_bytes_s && e.moves == 0)
            e.link_limited_time_s = e.bytes / out.link_capacity_bytes_s;
        e.link_keeps_up =
            e.peak_link_bytes_s <= out.link_capacity_bytes_s && e.link_bytes_s <= out.link_capacity_bytes_s;
        out.time_s += e.time_s;
        out.distance_mm += e.distance_mm;
        out.cut_mm += e.cut_mm;
        out.bytes += e.bytes;
        out.link_limited_time_s += e.link_limited_time_s;
    }
    out.passes = std::move(est);
    return out;
}

}  // namespace caustic::postproc
