// The report's wave-check section: a designed and an as-milled picture per
// patch on the designed one's white, a row per patch and the mean (rows under
// 0.7 shown as warnings), and the page's warning only when the mean is low.

#include <gtest/gtest.h>

#include <algorithm>

#include "caustic/report/wave_check_section.h"

namespace caustic::report {
namespace {

PatchWave patch(int cell, double designed_kept, double milled_kept) {
    PatchWave p;
    p.cell = cell;
    p.designed.irradiance = Image(3, 2, 0.0f);
    p.designed.irradiance.at(1, 0) = 4.0f;
    p.designed.irradiance.at(2, 1) = 1.0f;
    p.milled.irradiance = Image(3, 2, 0.5f);
    p.designed_kept = designed_kept;
    p.milled_kept = milled_kept;
    return p;
}

PatchWaveCheck check(double a, double b) {
    PatchWaveCheck c;
    c.patches = {patch(5, 0.99, a), patch(9, 0.98, b)};
    c.mean_designed_kept = 0.985;
    c.mean_milled_kept = 0.5 * (a + b);
    return c;
}

TEST(WaveCheckSection, PicturesTableAndWarning) {
    const WaveCheckPictures w = waveCheckSection(check(0.85, 0.4), "report/wave", false);
    ASSERT_EQ(w.pictures.size(), 4u);
    EXPECT_EQ(w.pictures[0].first, "report/wave-5-designed.png");
    EXPECT_EQ(w.pictures[1].first, "report/wave-5-milled.png");
    EXPECT_EQ(w.pictures[3].first, "report/wave-9-milled.png");
    // The designed picture's brightest pixel is white; the as-milled one on the same scale.
    const auto maxOf = [](const Image& im) { return *std::max_element(im.pixels.begin(), im.pixels.end()); };
    EXPECT_FLOAT_EQ(maxOf(w.pictures[0].second), 1.0f);
    EXPECT_LT(maxOf(w.pictures[1].second), 1.0f);
    const auto* table = std::get_if<HtmlTable>(&w.section.blocks[1]);
    ASSERT_NE(table, nullptr);
    ASSERT_EQ(table->rows.size(), 3u);
    EXPECT_EQ(table->rows[2].cells[0], "mean");
    EXPECT_EQ(table->rows[2].cells[4], "0.625");
    EXPECT_FALSE(table->rows[0].bad);
    EXPECT_TRUE(table->rows[1].bad);
    EXPECT_TRUE(table->rows[2].bad);
    const auto warning = waveCheckWarning(check(0.85, 0.4));
    ASSERT_TRUE(warning.has_value());
    EXPECT_NE(warning->find("0.62"), std::string::npos) << *warning;
    EXPECT_FALSE(waveCheckWarning(check(0.85, 0.8)).has_value());
    EXPECT_FALSE(waveCheckWarning(PatchWaveCheck{}).has_value());
}

TEST(WaveCheckSection, AnAlternativeFaceGetsItsColumnPictureAndMean) {
    PatchWaveCheck c = check(0.3, 0.4);
    for (PatchWave& p : c.patches) {
        p.alternative = p.milled;
        p.alternative_kept = 0.8;
    }
    c.mean_alternative_kept = 0.8;
    const WaveCheckPictures w = waveCheckSection(c, "report/wave", false, "with a continuous Z");
    ASSERT_EQ(w.pictures.size(), 6u);
    EXPECT_EQ(w.pictures[2].first, "report/wave-5-alternative.png");
    const auto* table = std::get_if<HtmlTable>(&w.section.blocks[1]);
    ASSERT_NE(table, nullptr);
    EXPECT_EQ(table->header.back(), "as milled with a continuous Z: kept");
    EXPECT_EQ(table->rows[2].cells.back(), "0.800");
    const auto warning = waveCheckWarning(c, 0.7, "with a continuous Z");
    ASSERT_TRUE(warning.has_value());
    EXPECT_NE(warning->find("with a continuous Z: 0.80"), std::string::npos) << *warning;
}

}  // namespace
}  // namespace caustic::report
