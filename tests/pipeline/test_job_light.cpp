// The job file's light source ([light] source_deg, or source_size_mm with
// source_distance_mm): the sun by default, the closed form for a lamp, and one
// clear refusal for each kind of bad value.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/job_config.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::TempDir;

const std::string kSource = CAUSTIC_SOURCE_DIR;

// The source angle a job file whose [light] table holds `keys` gives.
double sourceDeg(const TempDir& dir, const std::string& keys) {
    const auto path = dir / "job.toml";
    test::writeBytes(path, "[light]\n" + keys + "\n");
    pipeline::DesignJob job;
    pipeline::readJobFile(path, job);
    return job.source_deg;
}

// The one-line refusal of a [light] table holding `keys`.
std::string refusal(const TempDir& dir, const std::string& keys) {
    try {
        sourceDeg(dir, keys);
    } catch (const InputError& e) {
        return e.what();
    }
    return "accepted";
}

TEST(JobLight, TheSunByDefaultAndInThePaperJob) {
    EXPECT_EQ(pipeline::DesignJob{}.source_deg, 0.53);
    EXPECT_EQ(pipeline::DesignJob{}.source_deg, kSunSourceDeg);
    TempDir dir;
    EXPECT_EQ(sourceDeg(dir, "kind = \"collimated\""), kSunSourceDeg);  // a [light] table without a source
    pipeline::DesignJob paper;
    pipeline::readJobFile(kSource + "/configs/jobs/paper.toml", paper);
    EXPECT_EQ(paper.source_deg, kSunSourceDeg);
    pipeline::DesignJob small;
    pipeline::readJobFile(kSource + "/configs/jobs/small.toml", small);
    EXPECT_EQ(small.source_deg, kSunSourceDeg);
}

TEST(JobLight, AnAngleIsReadAsGivenZeroIsAPoint) {
    TempDir dir;
    EXPECT_EQ(sourceDeg(dir, "source_deg = 0"), 0.0);
    EXPECT_EQ(sourceDeg(dir, "source_deg = 2"), 2.0);  // an integer is a number too
    EXPECT_EQ(sourceDeg(dir, "source_deg = 1.25"), 1.25);
    EXPECT_EQ(sourceDeg(dir, "source_deg = 30.0"), kMaxSourceDeg);
}

TEST(JobLight, ALampsSizeAndDistanceGiveItsAngle) {
    TempDir dir;
    // A 20 mm lamp 2 m away: 2 atan(10 / 2000), in degrees.
    const double lamp = 2.0 * std::atan(10.0 / 2000.0) * 180.0 / std::numbers::pi;
    EXPECT_NEAR(sourceDeg(dir, "source_size_mm = 20.0\nsource_distance_mm = 2000.0"), lamp, 1e-12);
    EXPECT_NEAR(lamp, 0.573, 1e-3);
    // The sun (1.3914e9 km across, 1.496e8 km away) by size and distance: its 0.53 degrees.
    EXPECT_NEAR(sourceDeg(dir, "source_size_mm = 1.3914e15\nsource_distance_mm = 1.496e17"), 0.533, 1e-3);
    EXPECT_EQ(sourceDeg(dir, "source_size_mm = 0\nsource_distance_mm = 100"), 0.0);  // a point
}

TEST(JobLight, AnAngleAndASizeTogetherAreRefused) {
    TempDir dir;
    const std::string e = refusal(dir, "source_deg = 0.53\nsource_size_mm = 20.0\nsource_distance_mm = 2000.0");
    EXPECT_NE(e.find("job.toml: light.source_deg or light.source_size_mm + light.source_distance_mm, not both"),
              std::string::npos)
        << e;
    EXPECT_NE(refusal(dir, "source_deg = 0.53\nsource_size_mm = 20.0").find("not both"), std::string::npos);
}

TEST(JobLight, ASizeWithoutADistanceAndTheOtherWayRoundAreRefused) {
    TempDir dir;
    for (const char* keys : {"source_size_mm = 20.0", "source_distance_mm = 2000.0"}) {
        const std::string e = refusal(dir, keys);
        EXPECT_NE(e.find("light.source_size_mm and light.source_distance_mm go together"), std::string::npos) << e;
    }
}

TEST(JobLight, AnglesOutsideZeroToThirtyDegreesAreRefused) {
    TempDir dir;
    for (const char* keys : {"source_deg = -0.1", "source_deg = 30.5", "source_deg = 1e300"}) {
        const std::string e = refusal(dir, keys);
        EXPECT_NE(e.find("job.toml: light.source_deg must be between 0 and 30 degrees"), std::string::npos) << e;
    }
    // A lamp so near that it fills more than 30 degrees: the size and distance named.
    const std::string e = refusal(dir, "source_size_mm = 200.0\nsource_distance_mm = 100.0");
    EXPECT_NE(e.find("light.source_size_mm = 200 at source_distance_mm = 100 is 90 degrees across, more than 30"),
              std::string::npos)
        << e;
}

TEST(JobLight, NonFiniteValuesAreRefused) {
    TempDir dir;
    for (const char* keys : {"source_deg = nan", "source_deg = inf", "source_size_mm = inf\nsource_distance_mm = 1.0",
                             "source_size_mm = 1.0\nsource_distance_mm = nan"}) {
        const std::string e = refusal(dir, keys);
        EXPECT_NE(e.find("must be finite"), std::string::npos) << keys << ": " << e;
    }
}

TEST(JobLight, ANegativeSizeOrANonPositiveDistanceIsRefused) {
    TempDir dir;
    for (const char* keys :
         {"source_size_mm = -1.0\nsource_distance_mm = 100.0", "source_size_mm = 1.0\nsource_distance_mm = 0.0",
          "source_size_mm = 1.0\nsource_distance_mm = -5.0"}) {
        const std::string e = refusal(dir, keys);
        EXPECT_NE(e.find("job.toml: light: light source needs a size >= 0 and a distance > 0 in mm"), std::string::npos)
            << keys << ": " << e;
    }
}

TEST(JobLight, WrongTypesAndUnknownKeysAreRefused) {
    TempDir dir;
    EXPECT_NE(refusal(dir, "source_deg = \"0.53 deg\"").find("light.source_deg must be a number"), std::string::npos);
    EXPECT_NE(
        refusal(dir, "source_size_mm = true\nsource_distance_mm = 1.0").find("light.source_size_mm must be a number"),
        std::string::npos);
    EXPECT_NE(refusal(dir, "source_diameter_deg = 0.53").find("unknown key light.source_diameter_deg"),
              std::string::npos);
}

TEST(JobLight, RefusalsAreOneLine) {
    TempDir dir;
    for (const char* keys :
         {"source_deg = 40", "source_size_mm = 1.0", "source_deg = 1\nsource_distance_mm = 1",
          "source_size_mm = -1\nsource_distance_mm = 1", "source_size_mm = 200\nsource_distance_mm = 100"}) {
        const std::string e = refusal(dir, keys);
        EXPECT_NE(e, "accepted") << keys;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    }
}

}  // namespace
}  // namespace caustic
