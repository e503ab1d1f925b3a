#include "caustic/planner/lattice_chords.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace caustic::planner {

double pathHeightAt(const std::vector<double>& s, const std::vector<double>& z, double at) {
    assert(!s.empty() && s.size() == z.size());
    if (at <= s.front()) return z.front();
    if (at >= s.back()) return z.back();
    const std::size_t k = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), at) - s.begin());
    const double t = (at - s[k - 1]) / (s[k] - s[k - 1]);
    return z[k - 1] + t * (z[k] - z[k - 1]);
}

namespace {

constexpr double kSlackMm = 1e-9;  // rounding allowance on every band test (a picometre)

struct Candidate {
    std::int64_t n = 0;   // lattice level
    double z_mm = 0.0;    // n * dz
    double dev_mm = 0.0;  // z - p at its column
    bool in_band = true;
};

// Shortest-path cost: the chords, each weighted by its squared deviation from the path and by
// leaving the band (LatticeChordOptions), then the vertices' summed distance from the path.
struct Cost {
    double chords = std::numeric_limits<double>::infinity();
    double closeness_mm = 0.0;
    bool operator<(const Cost& o) const {
        return chords != o.chords ? chords < o.chords : closeness_mm < o.closeness_mm;
    }
};
constexpr double kFallbackChord = double(std::int64_t{1} << 30);  // to the next column, outside even the wide band
constexpr std::size_t kWideChordColumns = 300;  // a widened chord's reach (bounds the search in long gaps)

// The candidates of one column: the levels in the band, else the best lattice point.
void columnCandidates(double p, const Lattice& L, const Band& b, std::vector<Candidate>& out) {
    const auto lo = static_cast<std::int64_t>(std::ceil((p - b.below_mm - kSlackMm) / L.z_mm));
    const auto hi = static_cast<std::int64_t>(std::floor((p + b.above_mm + kSlackMm) / L.z_mm));
    for (std::int64_t n = lo; n <= hi; ++n) {
        const double z = static_cast<double>(n) * L.z_mm;
        out.push_back({n, z, z - p, true});
    }
    if (lo > hi) {
        const double z = static_cast<double>(lo) * L.z_mm;
        out.push_back({lo, z, z - p, false});
    }
}

// The end vertex of a column: the in-band point nearest the path (the higher on a tie), else the best point.
std::size_t endCandidate(const std::vector<Candidate>& c, std::size_t begin, std::size_t end) {
    std::size_t best = begin;
    for (std::size_t i = begin + 1; i < end; ++i)
        if (std::abs(c[i].dev_mm) <= std::abs(c[best].dev_mm)) best = i;
    return best;
}

}  // namespace

LatticeRun latticeChords(const std::vector<double>& s, const std::vector<double>& z, const Lattice& L,
                         const LatticeChordOptions& o) {
    assert(!s.empty() && s.size() == z.size() && L.xy_mm > 0.0 && L.z_mm > 0.0);
    const Band& band = o.band;
    const std::int64_t m0 = std::llround(s.front() / L.xy_mm), m1 = std::llround(s.back() / L.xy_mm);
    assert(m1 >= m0);
    const std::size_t columns = static_cast<std::size_t>(m1 - m0 + 1);
    auto sAt = [&](std::size_t c) { return static_cast<double>(m0 + static_cast<std::int64_t>(c)) * L.xy_mm; };

    // Candidates, column by column: [first[c], first[c + 1]).
    std::vector<Candidate> cand;
    std::vector<std::size_t> first(columns + 1, 0);
    std::vector<double> p_at(columns);
    cand.reserve(columns * 2);
    for (std::size_t c = 0; c < columns; ++c) {
        first[c] = cand.size();
        p_at[c] = pathHeightAt(s, z, sAt(c));
        columnCandidates(p_at[c], L, band, cand);
    }
    first[columns] = cand.size();
    std::vector<std::size_t> column_of(cand.size());
    for (std::size_t c = 0; c < columns; ++c)
        for (std::size_t i = first[c]; i < first[c + 1]; ++i) column_of[i] = c;

    const std::size_t source = endCandidate(cand, first[0], first[1]);
    const std::size_t sink = endCandidate(cand, first[columns - 1], first[columns]);
    std::vector<Cost> cost(cand.size());
    std::vector<std::size_t> pred(cand.size(), cand.size());
    std::vector<char> chord_in(cand.size(), 0);  // the chord into the candidate lies inside the band
    cost[source] = {0.0, std::abs(cand[source].dev_mm)};
    auto relax = [&](std::size_t a, std::size_t b, double chords, bool in) {
        const Cost c{cost[a].chords + chords, cost[a].closeness_mm + std::abs(cand[b].dev_mm)};
        if (c < cost[b]) {
            cost[b] = c;
            pred[b] = a;
            chord_in[b] = in;
        }
    };

    // Columns with no lattice point in the band, and the candidates that start a widened chord:
    // those in such a column, or just before one.
    std::vector<char> gap(columns, 0);
    for (std::size_t c = 0; c < columns; ++c) gap[c] = !cand[first[c]].in_band;
    // The widened band of a gap: never more below, up to a z step above (every column has a point in it).
    const double wide_above = std::max(band.above_mm, L.z_mm);

    // Candidates in column order are a topological order of the DAG.
    const double inf = std::numeric_limits<double>::infinity();
    for (std::size_t a = first[0]; a < cand.size(); ++a) {
        if (cost[a].chords == inf) continue;
        const std::size_t ca = column_of[a];
        if (ca + 1 >= columns) continue;
        // To the next column over, always possible: off the band unless the sweep below finds it in.
        for (std::size_t b = first[ca + 1]; b < first[ca + 2]; ++b) relax(a, b, 1.0 + kFallbackChord, false);
        const bool in = cand[a].in_band;
        bool wide = !in || gap[ca + 1];
        if (!in && !wide) continue;
        // The sweep: the slopes from a that keep every sample passed so far inside the band (and the widened band).
        const double sa = sAt(ca), za = cand[a].z_mm;
        std::size_t k = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), sa + kSlackMm) - s.begin());
        double lo = in ? -inf : inf, hi = in ? inf : -inf, wlo = -inf, whi = inf;
        const std::size_t reach = static_cast<std::size_t>(std::max(1, o.max_chord_columns));
        const std::size_t last = std::min(columns - 1, ca + reach);
        const std::size_t wide_last = std::min(last, ca + kWideChordColumns);
        // Over the columns (ca, cb] passed, with k = c - ca and q = path - za there: the sums for a
        // chord's squared deviation from the path, sum (g k - q)^2 times the column pitch (g: its rise
        // per column). Relative to the chord's start, so that nothing cancels.
        double skk = 0.0, skq = 0.0, sqq = 0.0;
        for (std::size_t cb = ca + 1; cb <= last; ++cb) {
            const double sb = sAt(cb);
            for (; k < s.size() && s[k] < sb - kSlackMm; ++k) {
                const double d = s[k] - sa, low = (z[k] - band.below_mm - kSlackMm - za) / d;
                lo = std::max(lo, low);
                hi = std::min(hi, (z[k] + band.above_mm + kSlackMm - za) / d);
                wlo = std::max(wlo, low);
                whi = std::min(whi, (z[k] + wide_above + kSlackMm - za) / d);
            }
            wide = wide && wlo <= whi && cb <= wide_last;
            const bool inside = lo <= hi;
            if (!inside && !wide) break;
            const double d = sb - sa, kc = static_cast<double>(cb - ca), q = p_at[cb] - za;
            skk += kc * kc, skq += kc * q, sqq += q * q;
            for (std::size_t b = first[cb]; b < first[cb + 1]; ++b) {
                const double slope = (cand[b].z_mm - za) / d;
                const bool in_chord = inside && cand[b].in_band && slope >= lo && slope <= hi;
                if (!in_chord && !(wide && slope >= wlo && slope <= whi)) continue;
                const double g = (cand[b].z_mm - za) / kc;
                const double deviation = std::max(0.0, g * g * skk - 2.0 * g * skq + sqq) * L.xy_mm;
                relax(a, b, 1.0 + o.deviation_weight * deviation + (in_chord ? 0.0 : o.off_band_chord), in_chord);
            }
        }
    }

    // Back from the sink, then without the vertices on the line between their neighbours.
    std::vector<std::size_t> path;
    for (std::size_t v = sink; v != cand.size(); v = pred[v]) {
        path.push_back(v);
        if (v == source) break;
    }
    assert(path.back() == source);
    std::reverse(path.begin(), path.end());
    LatticeRun run;
    for (std::size_t i = 0; i < path.size(); ++i) {
        const std::int64_t ms = m0 + static_cast<std::int64_t>(column_of[path[i]]), nz = cand[path[i]].n;
        // In the band: the vertex, and the chord to it.
        bool in = cand[path[i]].in_band && (i == 0 || chord_in[path[i]]);
        const std::size_t n = run.s_steps.size();
        if (n >= 2) {
            // Is the last kept vertex on the line from the one before it to this one?
            const std::int64_t ds1 = run.s_steps[n - 1] - run.s_steps[n - 2],
                               dz1 = run.z_steps[n - 1] - run.z_steps[n - 2];
            const std::int64_t ds2 = ms - run.s_steps[n - 2], dz2 = nz - run.z_steps[n - 2];
            if (ds1 * dz2 == dz1 * ds2) {  // dropped: the chord to this vertex now covers its chord too
                in = in && run.in_band.back();
                run.s_steps.pop_back();
                run.z_steps.pop_back();
                run.in_band.pop_back();
            }
        }
        run.s_steps.push_back(ms);
        run.z_steps.push_back(nz);
        run.in_band.push_back(in);
    }
    for (bool b : run.in_band) run.off_band_vertices += b ? 0 : 1;
    return run;
}

}  // namespace caustic::planner
