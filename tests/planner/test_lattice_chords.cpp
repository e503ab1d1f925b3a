#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <vector>

#include "caustic/planner/band_measure.h"
#include "caustic/planner/lattice_chords.h"

using namespace caustic::planner;

namespace {

struct Path {
    std::vector<double> s, z;
};

// Samples of f every `pitch` mm over [s0, s1].
template <class F>
Path sampled(F f, double s0, double s1, double pitch) {
    Path p;
    const int n = static_cast<int>(std::lround((s1 - s0) / pitch));
    for (int k = 0; k <= n; ++k) {
        p.s.push_back(s0 + k * pitch);
        p.z.push_back(f(p.s.back()));
    }
    return p;
}

double vs(const LatticeRun& r, std::size_t i, const Lattice& L) { return static_cast<double>(r.s_steps[i]) * L.xy_mm; }
double vz(const LatticeRun& r, std::size_t i, const Lattice& L) { return static_cast<double>(r.z_steps[i]) * L.z_mm; }

// The largest deviation above and below the path of the chords, sampled every `dt` mm.
struct Deviation {
    double above = -1e9, below = -1e9;
};
Deviation sampledDeviation(const Path& p, const LatticeRun& r, const Lattice& L, double dt) {
    Deviation d;
    for (std::size_t i = 0; i + 1 < r.s_steps.size(); ++i) {
        const double s0 = vs(r, i, L), s1 = vs(r, i + 1, L), z0 = vz(r, i, L), z1 = vz(r, i + 1, L);
        const int n = std::max(1, static_cast<int>(std::ceil((s1 - s0) / dt)));
        for (int k = 0; k <= n; ++k) {
            const double t = static_cast<double>(k) / n, s = s0 + t * (s1 - s0);
            const double e = z0 + t * (z1 - z0) - pathHeightAt(p.s, p.z, s);
            d.above = std::max(d.above, e);
            d.below = std::max(d.below, -e);
        }
    }
    return d;
}

// Brute force: every lattice point of every column within the band, every pair
// joined when the chord is inside the band sampled every 1 um, and the fewest
// chords from `from` to `to` by breadth-first search.
int bruteForceChords(const Path& p, const Lattice& L, const Band& b, std::int64_t m0, std::int64_t m1,
                     std::pair<std::int64_t, std::int64_t> from, std::pair<std::int64_t, std::int64_t> to) {
    std::vector<std::pair<std::int64_t, std::int64_t>> pts;
    for (std::int64_t m = m0; m <= m1; ++m) {
        const double pz = pathHeightAt(p.s, p.z, m * L.xy_mm);
        for (std::int64_t n = static_cast<std::int64_t>(std::floor((pz - 0.2) / L.z_mm)); n * L.z_mm <= pz + 0.2; ++n) {
            const double e = n * L.z_mm - pz;
            if (e >= -b.below_mm - 1e-9 && e <= b.above_mm + 1e-9) pts.push_back({m, n});
        }
    }
    auto index = [&](std::pair<std::int64_t, std::int64_t> q) {
        return static_cast<int>(std::find(pts.begin(), pts.end(), q) - pts.begin());
    };
    auto ok = [&](int a, int c) {
        const double s0 = pts[a].first * L.xy_mm, s1 = pts[c].first * L.xy_mm;
        const double z0 = pts[a].second * L.z_mm, z1 = pts[c].second * L.z_mm;
        const int n = static_cast<int>(std::lround((s1 - s0) / 1e-3));  // 1 um: every column and sample too
        for (int k = 0; k <= n; ++k) {
            const double t = static_cast<double>(k) / n;
            const double e = z0 + t * (z1 - z0) - pathHeightAt(p.s, p.z, s0 + t * (s1 - s0));
            if (e < -b.below_mm - 1e-9 || e > b.above_mm + 1e-9) return false;
        }
        return true;
    };
    const int src = index(from), dst = index(to);
    if (src >= static_cast<int>(pts.size()) || dst >= static_cast<int>(pts.size())) return -1;
    std::vector<int> dist(pts.size(), -1);
    std::queue<int> q;
    dist[src] = 0;
    q.push(src);
    while (!q.empty()) {
        const int a = q.front();
        q.pop();
        for (int c = 0; c < static_cast<int>(pts.size()); ++c)
            if (dist[c] < 0 && pts[c].first > pts[a].first && ok(a, c)) {
                dist[c] = dist[a] + 1;
                q.push(c);
            }
    }
    return dist[dst];
}

// The cut's deviation from the path at every lattice column of a run.
std::vector<double> columnDeviation(const Path& p, const LatticeRun& r, const Lattice& L) {
    std::vector<double> e;
    for (std::size_t i = 0; i + 1 < r.s_steps.size(); ++i)
        for (std::int64_t m = r.s_steps[i]; m < r.s_steps[i + 1]; ++m) {
            const double t =
                static_cast<double>(m - r.s_steps[i]) / static_cast<double>(r.s_steps[i + 1] - r.s_steps[i]);
            const double s = static_cast<double>(m) * L.xy_mm;
            e.push_back(vz(r, i, L) + t * (vz(r, i + 1, L) - vz(r, i, L)) - pathHeightAt(p.s, p.z, s));
        }
    return e;
}

// Neighbouring raster lines 0.02 mm apart over a surface tilted across them (0.13: the coupon's
// tall spot) and curved along them, with flats and a dome top between two 10 um levels: the
// cut's deviations from their paths, line against line, and how far below the path it goes.
struct Neighbours {
    double rms_line_to_line_mm = 0.0, rms_deviation_mm = 0.0, max_below_mm = 0.0;
    std::size_t chords = 0;
};
Neighbours neighbouringLines(const LatticeChordOptions& o) {
    const Lattice L{0.01, 0.01};
    Neighbours n;
    std::vector<double> previous;
    double pairs = 0.0, sum2 = 0.0, dev2 = 0.0, count = 0.0;
    for (int j = 0; j < 12; ++j) {
        const double y = 0.02 * j;
        auto f = [&](double s) { return 0.13 * y - 0.012 * (s - 1.5) * (s - 1.5) + 0.004 * std::sin(2.0 * s); };
        const Path p = sampled(f, 0.0, 3.0, 0.01);
        const LatticeRun r = latticeChords(p.s, p.z, L, o);
        n.chords += r.s_steps.size() - 1;
        n.max_below_mm = std::max(n.max_below_mm, sampledDeviation(p, r, L, 0.001).below);
        const std::vector<double> e = columnDeviation(p, r, L);
        for (double v : e) dev2 += v * v, count += 1.0;
        if (!previous.empty())
            for (std::size_t i = 0; i < e.size(); ++i)
                sum2 += (e[i] - previous[i]) * (e[i] - previous[i]), pairs += 1.0;
        previous = e;
    }
    n.rms_line_to_line_mm = std::sqrt(sum2 / pairs);
    n.rms_deviation_mm = std::sqrt(dev2 / count);
    return n;
}

}  // namespace

TEST(LatticeChords, AStraightLineThroughLatticePointsIsOneChord) {
    const Lattice L{0.01, 0.01};
    const Path p = sampled([](double s) { return 0.37 * s - 5.0; }, 0.0, 2.0, 0.02);  // 0.37 mm per mm
    const LatticeRun r = latticeChords(p.s, p.z, L);
    ASSERT_EQ(r.s_steps.size(), 2u);
    EXPECT_EQ(r.s_steps.front(), 0);
    EXPECT_EQ(r.s_steps.back(), 200);
    EXPECT_EQ(r.z_steps.front(), -500);
    EXPECT_EQ(r.z_steps.back(), -426);  // -5 + 0.74 mm
    EXPECT_EQ(r.off_band_vertices, 0u);
}

TEST(LatticeChords, AZeroBandPutsTheVerticesOnTheKinksLatticePoints) {
    // Slopes 0.37 then 0.5 then -0.2, kinks at lattice points (1.00, 0.37) and (2.00, 0.87):
    // with no band, every chord lies on the path, so the vertices are exactly the kinks.
    const Lattice L{0.01, 0.01};
    auto f = [](double s) { return s < 1.0 ? 0.37 * s : s < 2.0 ? 0.37 + 0.5 * (s - 1.0) : 0.87 - 0.2 * (s - 2.0); };
    const Path p = sampled(f, 0.0, 3.0, 0.02);
    LatticeChordOptions o;
    o.band = {0.0, 0.0};
    const LatticeRun r = latticeChords(p.s, p.z, L, o);
    ASSERT_EQ(r.s_steps.size(), 4u);
    EXPECT_EQ(r.s_steps, (std::vector<std::int64_t>{0, 100, 200, 300}));
    EXPECT_EQ(r.z_steps, (std::vector<std::int64_t>{0, 37, 87, 67}));
    EXPECT_EQ(r.off_band_vertices, 0u);
}

TEST(LatticeChords, AConstantSlopesLatticePointsAreTheVertices) {
    // z = 0.37 s: at column m the path is 3.7 m um, so the only lattice points within 0.05 um of
    // it are the columns m = 100 k (3.7 m mod 10 um is a multiple of 0.1 um, zero only there).
    // With chords of at most 150 columns the run from 0 to 3 mm must stop at 1 and 2 mm, and does
    // so inside the band (the vertices there are then dropped, being on the line); with at most 99
    // columns it cannot stay inside the band.
    const Lattice L{0.01, 0.01};
    const Path p = sampled([](double s) { return 0.37 * s; }, 0.0, 3.0, 0.02);
    LatticeChordOptions o;
    o.band = {0.00005, 0.00005};
    o.max_chord_columns = 150;
    const LatticeRun r = latticeChords(p.s, p.z, L, o);
    EXPECT_EQ(r.s_steps, (std::vector<std::int64_t>{0, 300}));
    EXPECT_EQ(r.z_steps, (std::vector<std::int64_t>{0, 111}));
    EXPECT_EQ(r.off_band_vertices, 0u);
    o.max_chord_columns = 99;
    EXPECT_GT(latticeChords(p.s, p.z, L, o).off_band_vertices, 0u);
    // Parallel to it 0.5 um above the lattice line: one chord along that line, 0.5 um below the path.
    const Path q = sampled([](double s) { return 0.37 * s + 0.0005; }, 0.0, 3.0, 0.02);
    o.band = {0.0, 0.0006};
    o.max_chord_columns = 2000;
    const LatticeRun rq = latticeChords(q.s, q.z, L, o);
    EXPECT_EQ(rq.s_steps, (std::vector<std::int64_t>{0, 300}));
    EXPECT_EQ(rq.z_steps, (std::vector<std::int64_t>{0, 111}));
}

TEST(LatticeChords, AParabolasChordsAreAsLongAsItsSagAllows) {
    // p = c s^2: a chord with both ends at the band's bottom sags c D^2 / 4 above the path at
    // its middle, so no chord is longer than D = 2 sqrt((above + below) / c); on a fine
    // lattice the fewest chords come close to that.
    const double c = 2.0;
    const Lattice L{0.001, 0.001};
    const Band band{0.002, 0.001};
    const Path p = sampled([&](double s) { return c * s * s; }, 0.0, 2.0, 0.02);
    LatticeChordOptions o;
    o.band = band;
    o.deviation_weight = 0.0;  // the fewest chords in the band
    o.off_band_chord = 1e6;
    const LatticeRun r = latticeChords(p.s, p.z, L, o);
    const double dmax = 2.0 * std::sqrt((band.above_mm + band.below_mm) / c);  // 0.0775 mm
    double longest = 0.0;
    for (std::size_t i = 0; i + 1 < r.s_steps.size(); ++i) longest = std::max(longest, vs(r, i + 1, L) - vs(r, i, L));
    EXPECT_LE(longest, std::hypot(dmax, 0.02) + 1e-9);  // the samples, 0.02 mm apart, need not sit at a chord's middle
    EXPECT_GE(longest, 0.8 * dmax);
    const double chords = static_cast<double>(r.s_steps.size() - 1);
    EXPECT_GE(chords, std::ceil(2.0 / dmax));
    EXPECT_LE(chords, 1.25 * 2.0 / dmax + 2.0);
    EXPECT_EQ(r.off_band_vertices, 0u);
    const Deviation d = sampledDeviation(p, r, L, 1e-4);
    EXPECT_LE(d.above, band.above_mm + 1e-9);
    EXPECT_LE(d.below, band.below_mm + 1e-9);
}

TEST(LatticeChords, EveryPointOfEveryChordIsInsideTheBandOnRandomPaths) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const Lattice lattices[] = {{0.01, 0.01}, {0.004, 0.004}, {0.001, 0.001}, {0.01, 0.0025}};
    int chords_checked = 0;
    for (int trial = 0; trial < 60; ++trial) {
        const Lattice L = lattices[trial % 4];
        const double a1 = 0.05 * u(rng), w1 = 2.0 + 10.0 * u(rng), a2 = 0.002 * u(rng), w2 = 20.0 + 60.0 * u(rng);
        const double phase = 6.0 * u(rng), base = -10.0 * u(rng);
        auto f = [&](double s) { return base + a1 * std::sin(w1 * s + phase) + a2 * std::cos(w2 * s); };
        const double s0 = 0.02 * std::floor(5.0 * u(rng));
        const Path p = sampled(f, s0, s0 + 1.0 + 2.0 * u(rng), 0.02);
        LatticeChordOptions o;
        o.band = {0.001 + 0.003 * u(rng), 0.0005 + 0.001 * u(rng)};
        const LatticeRun r = latticeChords(p.s, p.z, L, o);
        ASSERT_GE(r.s_steps.size(), 2u);
        EXPECT_EQ(r.s_steps.front(), std::llround(p.s.front() / L.xy_mm));
        EXPECT_EQ(r.s_steps.back(), std::llround(p.s.back() / L.xy_mm));
        for (std::size_t i = 0; i + 1 < r.s_steps.size(); ++i) {
            EXPECT_LT(r.s_steps[i], r.s_steps[i + 1]);
            if (!r.in_band[i] || !r.in_band[i + 1]) continue;
            // A chord into an in-band vertex from another: inside the band at every point (1 um apart).
            LatticeRun one;
            one.s_steps = {r.s_steps[i], r.s_steps[i + 1]};
            one.z_steps = {r.z_steps[i], r.z_steps[i + 1]};
            const Deviation d = sampledDeviation(p, one, L, 0.001);
            ++chords_checked;
            EXPECT_LE(d.above, o.band.above_mm + 1e-9) << "trial " << trial << " chord " << i;
            EXPECT_LE(d.below, o.band.below_mm + 1e-9) << "trial " << trial << " chord " << i;
        }
        // Never more below than the band allows, anywhere; above, at most a z step in a gap.
        const Deviation all = sampledDeviation(p, r, L, 0.001);
        EXPECT_LE(all.below, o.band.below_mm + 1e-9) << "trial " << trial;
        EXPECT_LE(all.above, std::max(o.band.above_mm, L.z_mm) + 1e-9) << "trial " << trial;
    }
    EXPECT_GT(chords_checked, 300);
}

TEST(LatticeChords, FewestChordsAgreeWithBruteForceOnSmallCases) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int compared = 0;
    for (int trial = 0; trial < 120 && compared < 40; ++trial) {
        const Lattice L = trial % 2 ? Lattice{0.01, 0.001} : Lattice{0.01, 0.01};
        const double a = 0.02 * u(rng), w = 5.0 + 20.0 * u(rng), ph = 6.0 * u(rng), slope = 0.4 * (u(rng) - 0.5);
        const Path p = sampled([&](double s) { return slope * s + a * std::sin(w * s + ph); }, 0.0, 0.3, 0.02);
        LatticeChordOptions o;
        o.band = {0.001 + 0.002 * u(rng), 0.0005 + 0.001 * u(rng)};
        o.deviation_weight = 0.0;  // the fewest chords in the band
        o.off_band_chord = 1e6;
        const LatticeRun r = latticeChords(p.s, p.z, L, o);
        if (r.off_band_vertices > 0) continue;
        const int best = bruteForceChords(p, L, o.band, r.s_steps.front(), r.s_steps.back(),
                                          {r.s_steps.front(), r.z_steps.front()}, {r.s_steps.back(), r.z_steps.back()});
        ASSERT_GT(best, 0) << "trial " << trial;
        EXPECT_EQ(static_cast<int>(r.s_steps.size()) - 1, best) << "trial " << trial;
        ++compared;
    }
    EXPECT_GE(compared, 30);
}

TEST(LatticeChords, WhereNoLatticePointIsInTheBandTheVertexIsTheBestOne) {
    // A flat at 2.5 um above a level, then a 20 um step: the flat's columns have no lattice
    // point within [-1, +2] um, so its vertices are the level above (7.5 um up); the rounded
    // flat is one chord all the same (the points between are on the line).
    const Lattice L{0.01, 0.01};
    auto f = [](double s) { return s < 1.0 ? 0.0025 : 0.0225; };
    const Path p = sampled(f, 0.01, 2.01, 0.02);
    const LatticeRun r = latticeChords(p.s, p.z, L);
    EXPECT_GT(r.off_band_vertices, 0u);
    for (std::size_t i = 0; i < r.s_steps.size(); ++i) EXPECT_FALSE(r.in_band[i]);
    EXPECT_LE(r.s_steps.size(), 4u);  // flat, the step, flat
    EXPECT_EQ(r.z_steps.front(), 1);
    EXPECT_EQ(r.z_steps.back(), 3);
}

TEST(BandMeasure, ExactAtBreakpointsAndAgreesWithDenseSampling) {
    // One grid row of a compensated map, a move along it, the deviation against 0.1 um sampling.
    Heightmap g(50, 3, 0.02, 0.0, 0.0, 0.0);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-0.003, 0.003);
    for (int i = 0; i < g.nx; ++i) g.at(i, 1) = u(rng);
    const double y = g.yMm(1);
    const Point3 a{0.013, y, 0.001}, b{0.9, y, -0.0015};
    BandMeasure m;
    const Band band{0.002, 0.001};
    ASSERT_TRUE(measureMove(m, g, 'x', band, a, b));
    EXPECT_FALSE(measureMove(m, g, 'x', band, a, {0.9, y + 0.01, 0.0}));  // not along a line
    double above = -1.0, below = -1.0, outside = 0.0;
    const int n = 200000;
    for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n, s = a.x_mm + t * (b.x_mm - a.x_mm);
        const double uu = std::clamp(s / g.pixel_mm - 0.5, 0.0, static_cast<double>(g.nx - 1));
        const int i = std::min(static_cast<int>(uu), g.nx - 2);
        const double pz = g.at(i, 1) + (uu - i) * (g.at(i + 1, 1) - g.at(i, 1));
        const double e = a.z_mm + t * (b.z_mm - a.z_mm) - pz;
        above = std::max(above, e);
        below = std::max(below, -e);
        if (k < n && (e > band.above_mm || e < -band.below_mm)) outside += (b.x_mm - a.x_mm) / n;
    }
    // Samples 4.4 nm apart on a deviation of slope <= 0.6 miss its breakpoints by < 3 nm.
    EXPECT_NEAR(m.max_above_mm, above, 3e-6);
    EXPECT_NEAR(m.max_below_mm, below, 3e-6);
    EXPECT_GE(m.max_above_mm, above - 1e-15);  // exact: never less than any sample
    EXPECT_GE(m.max_below_mm, below - 1e-15);
    EXPECT_NEAR(m.outside_mm, outside, 1e-4);
    EXPECT_NEAR(m.line_mm, b.x_mm - a.x_mm, 1e-12);
}

TEST(LatticeChords, TheCutStaysCloseToThePathSoNeighbouringLinesAgree) {
    // The fewest chords in the band leave each line anywhere in it (+2 / -1 um), and up to a z
    // step above where no lattice point is in it: neighbouring lines disagree by microns, a
    // slope across the lines of 0.05 per micron at 0.02 mm. Weighting each chord by its squared
    // deviation keeps every line close to its path, so they agree, for a few more chords.
    LatticeChordOptions fewest;
    fewest.deviation_weight = 0.0;
    fewest.off_band_chord = 1e6;
    const Neighbours a = neighbouringLines(fewest);
    const Neighbours b = neighbouringLines(LatticeChordOptions{});
    // Measured: 2.6 um between neighbours (2.6 um RMS from the path) in 39 chords, against 1.7 um
    // (1.8 um) in 61.
    EXPECT_GT(a.rms_line_to_line_mm, 0.0022);
    EXPECT_LT(b.rms_line_to_line_mm, 0.0020);
    EXPECT_LT(b.rms_line_to_line_mm, 0.75 * a.rms_line_to_line_mm);
    EXPECT_LT(b.rms_deviation_mm, 0.75 * a.rms_deviation_mm);
    EXPECT_LE(b.chords, 2 * a.chords);  // the commands stay within budget
    EXPECT_LE(a.max_below_mm, fewest.band.below_mm + 1e-9);
    EXPECT_LE(b.max_below_mm, LatticeChordOptions{}.band.below_mm + 1e-9);  // never a gouge
}
