#pragma once
// Toolpaths and checks shared by the post-processor tests.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "caustic/planner/toolpath.h"
#include "caustic/postproc/post_options.h"
#include "caustic/postproc/program_reader.h"

namespace caustic::test {

// The EGX-600 defaults with the 100 mm stock: envelope in the work frame.
inline postproc::PostOptions egxOptions() {
    postproc::PostOptions o;
    o.envelope_mm = postproc::envelopeInWorkFrame(o.machine, planner::Stock{});
    return o;
}

// A zig-zag raster along x over [x0, x0 + w] x [y0, y0 + h] of a bumpy surface
// z = depth * (...) below 0, with `spacing_mm` between points and rows. When
// `on_grid` is false, points are offset by a third of a step (so XY rounds).
inline planner::ToolpathPass rasterPass(const std::string& name, double x0, double y0, double w, double h,
                                        double spacing_mm, double depth_mm, bool on_grid = true, double safe_z = 5.0) {
    planner::ToolpathPass p;
    p.name = name;
    p.stepover_mm = spacing_mm;
    p.feed_mm_s = 5.0;
    p.plunge_feed_mm_s = 2.0;
    p.rapid_mm_s = 25.0;
    p.spindle_rpm = 20000.0;
    p.safe_z_mm = safe_z;
    const double off = on_grid ? 0.0 : 0.00337;
    const int nx = static_cast<int>(std::lround(w / spacing_mm)), ny = static_cast<int>(std::lround(h / spacing_mm));
    auto surface = [&](double x, double y) {
        return -depth_mm * (0.6 + 0.25 * std::sin(0.7 * x + 0.3) * std::cos(0.45 * y) + 0.1 * std::sin(3.1 * x * y));
    };
    using K = planner::MoveKind;
    for (int j = 0; j <= ny; ++j) {
        const double y = y0 + j * spacing_mm + off;
        for (int k = 0; k <= nx; ++k) {
            const int i = (j % 2 == 0) ? k : nx - k;
            const double x = x0 + i * spacing_mm + off;
            const double z = surface(x, y);
            if (k == 0 && j == 0) {
                p.moves.push_back({K::Rapid, {x, y, safe_z}});
                p.moves.push_back({K::Plunge, {x, y, z}});
            } else {  // along the row, and the step to the next row
                p.moves.push_back({K::Cut, {x, y, z}});
            }
        }
        if (j == ny) p.moves.push_back({K::Rapid, {p.moves.back().to.x_mm, y, safe_z}});
    }
    return p;
}

inline planner::Toolpath sampleToolpath(bool on_grid = true) {
    planner::Toolpath t;
    t.machine = "Roland EGX-600";
    t.tool = "C2-171-010K";
    t.park_mm = {0.0, 95.0, 20.0};
    t.passes.push_back(rasterPass("draft", 10.0, 10.0, 3.2, 0.96, 0.16, 1.5, on_grid));
    t.passes.back().feed_mm_s = 8.0;
    t.passes.back().spindle_rpm = 15000.0;
    t.passes.push_back(rasterPass("fine", 10.0, 10.0, 1.0, 0.2, 0.02, 1.3, on_grid, 3.0));
    return t;
}

// Every toolpath point, in order, is the end of a parsed move: XY within half a
// step, Z at or above it by less than `z_above_mm` (heights round up, never down);
// the moves between two matched points are not feed moves at other places.
// Speeds: the parsed feed of a Cut is the pass's feed rounded down by < 0.1 mm/s.
inline void expectRoundTrip(const planner::Toolpath& path, const std::vector<postproc::CanonicalMove>& moves,
                            double step_mm, double z_above_mm, bool check_feeds) {
    std::size_t at = 0;
    const double half = 0.5 * step_mm + 1e-9;
    for (const planner::ToolpathPass& pass : path.passes) {
        for (std::size_t i = 0; i < pass.moves.size(); ++i) {
            const planner::ToolpathMove& m = pass.moves[i];
            const std::size_t start = at;
            bool found = false;
            for (; at < moves.size(); ++at) {
                const planner::Point3& q = moves[at].to_mm;
                if (std::abs(q.x_mm - m.to.x_mm) <= half && std::abs(q.y_mm - m.to.y_mm) <= half &&
                    q.z_mm >= m.to.z_mm - 1e-8 && q.z_mm < m.to.z_mm + z_above_mm) {
                    found = true;
                    break;
                }
            }
            ASSERT_TRUE(found) << pass.name << " move " << i << " (" << m.to.x_mm << ", " << m.to.y_mm << ", "
                               << m.to.z_mm << ") not found after parsed move " << start;
            // Only the writer's own positioning may come between: no cutting elsewhere.
            if (m.kind == planner::MoveKind::Cut) {
                EXPECT_EQ(at, start) << pass.name << " move " << i << ": extra moves before a cut";
                if (check_feeds) {
                    EXPECT_LE(moves[at].feed_mm_s, pass.feed_mm_s + 1e-9);
                    EXPECT_GT(moves[at].feed_mm_s, pass.feed_mm_s - 0.1 - 1e-9);
                }
            }
            if (m.kind != planner::MoveKind::Rapid) {
                EXPECT_TRUE(moves[at].spindle_on) << pass.name << " move " << i;
            }
            ++at;
        }
    }
}

// Every feed move below `clear_z` runs with the spindle on; the last move ends
// at `park` (raised) with the spindle off.
inline void expectSafe(const std::vector<postproc::CanonicalMove>& moves, const postproc::MachineState& end,
                       double clear_z, const planner::Point3& park, double step_mm) {
    ASSERT_FALSE(moves.empty());
    for (std::size_t k = 1; k < moves.size(); ++k) {  // the first starts where the tool was: unknown
        const auto& m = moves[k];
        if (std::min(m.from_mm.z_mm, m.to_mm.z_mm) < clear_z - 1e-9) {
            EXPECT_TRUE(m.spindle_on) << "move " << k << " goes below the safe height with the spindle off";
            // Below the safe height, a rapid only goes straight up (a retract).
            if (m.motion == postproc::Motion::Rapid) {
                EXPECT_TRUE(m.to_mm.z_mm > m.from_mm.z_mm && m.to_mm.x_mm == m.from_mm.x_mm &&
                            m.to_mm.y_mm == m.from_mm.y_mm)
                    << "move " << k << " is a rapid below the safe height";
            }
        }
    }
    EXPECT_FALSE(end.spindle_on);
    EXPECT_NEAR(end.position_mm.x_mm, park.x_mm, 0.5 * step_mm);
    EXPECT_NEAR(end.position_mm.y_mm, park.y_mm, 0.5 * step_mm);
    EXPECT_GE(end.position_mm.z_mm, park.z_mm - 1e-9);
    EXPECT_GE(end.position_mm.z_mm, clear_z - 1e-9);
    // The last move that changes the tip's height goes up.
    for (std::size_t k = moves.size(); k-- > 0;)
        if (moves[k].to_mm.z_mm != moves[k].from_mm.z_mm) {
            EXPECT_GT(moves[k].to_mm.z_mm, moves[k].from_mm.z_mm);
            break;
        }
}

}  // namespace caustic::test
