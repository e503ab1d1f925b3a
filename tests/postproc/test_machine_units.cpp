#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "caustic/postproc/machine_units.h"

using namespace caustic::postproc;
using caustic::planner::Point3;

TEST(MachineUnits, HeightsRoundUpAndXyToNearest) {
    EXPECT_EQ(quantise({0.1, 0.2, 0.1}, 0.01, 1.0), (StepPoint{10, 20, 10}));  // 0.1 is 10 steps, not 11
    EXPECT_EQ(quantise({1.234, -1.236, -0.501}, 0.01, 0.0), (StepPoint{123, -124, -50}));
    EXPECT_EQ(quantise({0, 0, -0.509}, 0.01, 0.0).z, -50);
    EXPECT_EQ(quantise({0, 0, 0.5001}, 0.01, 0.0).z, 51);
    EXPECT_EQ(quantise({0, 0, -3.0}, 0.025, 0.0).z, -120);  // MDX-15 steps
}

TEST(MachineUnits, XyRoundingRaisesTheHeightByTheSlopeBound) {
    // x moves by 0.004 mm; with slope bound 1 the height must rise by 0.004 first.
    const StepPoint q = quantise({1.004, 2.0, -0.998}, 0.01, 1.0);
    EXPECT_EQ(q.x, 100);
    EXPECT_EQ(q.z, -99);  // -0.998 + 0.004 = -0.994 -> up to -0.99
    EXPECT_EQ(quantise({1.004, 2.0, -0.998}, 0.01, 0.0).z, -99);
    EXPECT_EQ(quantise({1.004, 2.0, -0.9999}, 0.01, 0.0).z, -99);
    EXPECT_EQ(quantise({1.004, 2.0, -0.9999}, 0.01, 1.0).z, -99);  // -0.9959 -> -0.99
    EXPECT_EQ(quantise({1.004, 2.0, -1.003}, 0.01, 1.0).z, -99);   // -0.999 -> -0.99
    EXPECT_EQ(quantise({1.004, 2.0, -1.003}, 0.01, 0.0).z, -100);
}

TEST(MachineUnits, MergeDropsOnlyPointsOnOrBelowTheLine) {
    // A straight row: the middle points go.
    std::vector<StepPoint> row = {{0, 0, 0}, {1, 0, 1}, {2, 0, 2}, {3, 0, 3}};
    EXPECT_EQ(mergeOneSided(row, 0.0), (std::vector<bool>{true, false, false, true}));
    // A point above the line stays (the line would cut under it).
    row = {{0, 0, 0}, {1, 0, 1}, {2, 0, 0}};
    EXPECT_EQ(mergeOneSided(row, 5.0), (std::vector<bool>{true, true, true}));
    // A point below the line goes within the tolerance, stays beyond it.
    row = {{0, 0, 0}, {1, 0, -1}, {2, 0, 0}};
    EXPECT_EQ(mergeOneSided(row, 1.0), (std::vector<bool>{true, false, true}));
    EXPECT_EQ(mergeOneSided(row, 0.5), (std::vector<bool>{true, true, true}));
    // A turn in XY stays.
    row = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
    EXPECT_EQ(mergeOneSided(row, 1.0), (std::vector<bool>{true, true, true}));
    // Going back along the line stays.
    row = {{0, 0, 0}, {2, 0, 0}, {1, 0, 0}};
    EXPECT_EQ(mergeOneSided(row, 1.0), (std::vector<bool>{true, true, true}));
}

TEST(MachineUnits, MergedPolylineIsNeverBelowAndWithinTolerance) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> dz(-3, 3);
    for (double tol : {0.0, 0.5, 1.0, 2.5}) {
        std::vector<StepPoint> row;
        std::int64_t z = 0;
        for (int i = 0; i < 2000; ++i) {
            z += (i % 7 < 3) ? 1 : dz(rng);  // straight stretches and noise
            row.push_back({2 * i, 5, z});
        }
        const std::vector<bool> keep = mergeOneSided(row, tol);
        std::size_t a = 0, kept = 1;
        for (std::size_t j = 1; j < row.size(); ++j) {
            if (!keep[j]) continue;
            ++kept;
            for (std::size_t k = a + 1; k < j; ++k) {  // dropped points between kept a and j
                const double t = static_cast<double>(row[k].x - row[a].x) / static_cast<double>(row[j].x - row[a].x);
                const double line = row[a].z + t * static_cast<double>(row[j].z - row[a].z);
                EXPECT_GE(line, row[k].z - 1e-9) << "tol " << tol << " point " << k;
                EXPECT_LE(line, row[k].z + tol + 1e-9) << "tol " << tol << " point " << k;
            }
            a = j;
        }
        EXPECT_TRUE(keep.front() && keep.back());
        if (tol > 0) {
            EXPECT_LT(kept, row.size() * 3 / 4) << "tol " << tol;
        }
    }
}
