// PSNR, SSIM and the target comparison: against scikit-image 0.19 fixtures
// (tests/fixtures/make_metric_fixtures.py) and against closed forms.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "caustic/core/simulation/metrics.h"
#include "caustic/core/util/error.h"
#include "caustic/core/util/image.h"

namespace caustic {
namespace {

using nlohmann::json;

// Our SSIM copies skimage's arithmetic step by step in double, so only
// summation-order rounding (~1e-16) separates the two; 1e-9 leaves room for a
// different libm exp() and still catches real deviations: skipping the crop
// moves these fixtures by 6e-3..5e-2, scipy's default truncate=4 (13 taps) by
// 2e-7..2e-4. (The border mode cannot be caught: see ssim() in metrics.cpp.)
constexpr double kSsimTolerance = 1e-9;
constexpr double kPsnrToleranceDb = 1e-9;

const json& fixtures() {
    static const json doc = [] {
        const std::string path = std::string(CAUSTIC_FIXTURE_DIR) + "/metrics.json";
        std::ifstream in(path);
        if (!in) throw std::runtime_error("cannot open " + path);
        return json::parse(in);
    }();
    return doc;
}

// The fixture pixels are multiples of 2^-20, so float holds them exactly.
Image imageFrom(const json& c, const char* key) {
    Image img(c.at("width").get<int>(), c.at("height").get<int>());
    const json& values = c.at(key);
    EXPECT_EQ(values.size(), img.pixels.size());
    for (std::size_t i = 0; i < img.pixels.size(); ++i) {
        const double v = values[i].get<double>();
        img.pixels[i] = static_cast<float>(v);
        EXPECT_EQ(static_cast<double>(img.pixels[i]), v) << key << "[" << i << "] is not a float";
    }
    return img;
}

Image randomImage(int w, int h, unsigned seed, float lo = 0.0f, float hi = 1.0f) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> dist(lo, hi);
    Image img(w, h);
    for (float& v : img.pixels) v = dist(rng);
    return img;
}

Image scaled(const Image& img, float factor) {
    Image out = img;
    for (float& v : out.pixels) v *= factor;
    return out;
}

TEST(MetricFixtures, WereMadeWithSkimage019) {
    const json& doc = fixtures();
    EXPECT_EQ(doc.at("skimage_version").get<std::string>().rfind("0.19", 0), 0u);
    EXPECT_GE(doc.at("cases").size(), 5u);
}

TEST(MetricFixtures, SsimMatchesSkimage) {
    double maxDiff = 0.0;
    for (const json& c : fixtures().at("cases")) {
        SCOPED_TRACE(c.at("name").get<std::string>());
        const Image a = imageFrom(c, "a");
        const Image b = imageFrom(c, "b");
        const double expected = c.at("ssim").get<double>();
        const double got = ssim(a, b);
        EXPECT_NEAR(got, expected, kSsimTolerance);
        maxDiff = std::max(maxDiff, std::abs(got - expected));
    }
    std::cout << "[ metrics  ] max |ssim - skimage| = " << maxDiff << "\n";
    RecordProperty("max_ssim_diff", std::to_string(maxDiff));
}

TEST(MetricFixtures, PsnrMatchesSkimage) {
    double maxDiff = 0.0;
    for (const json& c : fixtures().at("cases")) {
        SCOPED_TRACE(c.at("name").get<std::string>());
        const Image a = imageFrom(c, "a");
        const Image b = imageFrom(c, "b");
        const double got = psnr(a, b, c.at("psnr_peak").get<double>());
        if (c.at("psnr_db").is_null()) {  // null = +inf (identical images)
            EXPECT_EQ(got, std::numeric_limits<double>::infinity());
            continue;
        }
        const double expected = c.at("psnr_db").get<double>();
        EXPECT_NEAR(got, expected, kPsnrToleranceDb);
        maxDiff = std::max(maxDiff, std::abs(got - expected));
    }
    std::cout << "[ metrics  ] max |psnr - skimage| = " << maxDiff << " dB\n";
    RecordProperty("max_psnr_diff_db", std::to_string(maxDiff));
}

TEST(Ssim, ImageWithItselfIsOne) {
    const Image img = randomImage(30, 20, 7);
    // Every term of the map is then x/x for the same bits: exactly 1.
    EXPECT_EQ(ssim(img, img), 1.0);
    EXPECT_EQ(ssim(Image(11, 11, 0.0f), Image(11, 11, 0.0f)), 1.0);
}

TEST(Ssim, IsSymmetric) {
    const Image a = randomImage(25, 19, 1);
    const Image b = randomImage(25, 19, 2);
    EXPECT_NEAR(ssim(a, b), ssim(b, a), 1e-15);
}

TEST(Ssim, ConstantImagesReduceToTheLuminanceTerm) {
    // No variance: the contrast-structure term is C2/C2 = 1 and only
    // (2·μa·μb + C1) / (μa² + μb² + C1) remains.
    const double ca = 0.25, cb = 0.5, c1 = 1e-4;
    const double expected = (2 * ca * cb + c1) / (ca * ca + cb * cb + c1);
    EXPECT_NEAR(ssim(Image(13, 12, 0.25f), Image(13, 12, 0.5f)), expected, 1e-12);
}

TEST(Ssim, RejectsBadInput) {
    EXPECT_THROW(ssim(Image(20, 20), Image(20, 21)), InputError);
    EXPECT_THROW(ssim(Image(10, 20), Image(10, 20)), InputError);
    EXPECT_THROW(ssim(Image(20, 10), Image(20, 10)), InputError);
    EXPECT_THROW(ssim(Image(), Image()), InputError);
    EXPECT_NO_THROW(ssim(Image(11, 11), Image(11, 11)));
}

TEST(Psnr, ConstantOffsetIsMinusTwentyLogOffset) {
    // Pixels on a 1/256 grid and offsets that are powers of two (or small
    // multiples): a + d is exact in float, so the MSE is exactly d².
    Image a(17, 9);
    for (std::size_t i = 0; i < a.pixels.size(); ++i) a.pixels[i] = static_cast<float>(i % 128) / 256.0f;
    for (const float d : {0.5f, 0.125f, 0.09375f, 1.0f / 1024.0f}) {
        Image b = a;
        for (float& v : b.pixels) v += d;
        EXPECT_NEAR(psnr(a, b, 1.0), -20.0 * std::log10(static_cast<double>(d)), 1e-12) << "d = " << d;
        EXPECT_NEAR(psnr(b, a, 1.0), -20.0 * std::log10(static_cast<double>(d)), 1e-12) << "d = " << d;
    }
}

TEST(Psnr, PeakEntersAsTwentyLogPeak) {
    const Image a = randomImage(12, 12, 3);
    const Image b = randomImage(12, 12, 4);
    EXPECT_NEAR(psnr(a, b, 4.0) - psnr(a, b, 1.0), 20.0 * std::log10(4.0), 1e-12);
}

TEST(Psnr, IdenticalImagesAreInfinite) {
    const Image a = randomImage(5, 3, 5);
    EXPECT_EQ(psnr(a, a, 1.0), std::numeric_limits<double>::infinity());
}

TEST(Psnr, RejectsBadInput) {
    try {
        psnr(Image(32, 24), Image(31, 24), 1.0);
        FAIL() << "no exception for a size mismatch";
    } catch (const InputError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("32x24"), std::string::npos) << msg;
        EXPECT_NE(msg.find("31x24"), std::string::npos) << msg;
    }
    EXPECT_THROW(psnr(Image(), Image(), 1.0), InputError);
    EXPECT_THROW(psnr(Image(0, 5), Image(0, 5), 1.0), InputError);
    EXPECT_THROW(psnr(Image(4, 4), Image(4, 4), 0.0), InputError);
    EXPECT_THROW(psnr(Image(4, 4), Image(4, 4), -1.0), InputError);
    EXPECT_THROW(psnr(Image(4, 4), Image(4, 4), std::nan("")), InputError);
}

// A bright target and a dim, noisy "simulation" of it.
struct Pair {
    Image target;
    Image result;
};

Pair makePair() {
    Pair p{Image(40, 32), Image(40, 32)};
    std::mt19937 rng(11);
    std::normal_distribution<float> noise(0.0f, 0.05f);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 40; ++x) {
            const float dx = (x - 18.0f) / 6.0f, dy = (y - 15.0f) / 5.0f;
            const float v = 3.0f * std::exp(-(dx * dx + dy * dy)) + 0.2f;
            p.target.at(x, y) = v;
            p.result.at(x, y) = std::max(0.0f, 0.01f * v * (1.0f + noise(rng)));
        }
    return p;
}

TEST(MetricsCompareToTarget, IsInvariantToScalingTheResult) {
    const Pair p = makePair();
    const ImageComparison ref = compareToTarget(p.target, p.result);
    EXPECT_GT(ref.psnr_db, 10.0);
    EXPECT_LT(ref.psnr_db, 60.0);
    EXPECT_GT(ref.ssim, 0.5);
    EXPECT_LT(ref.ssim, 1.0);
    // Powers of two scale every float and every sum exactly: same bits.
    for (const float c : {0.0078125f, 4.0f, 1024.0f}) {
        const ImageComparison got = compareToTarget(p.target, scaled(p.result, c));
        EXPECT_EQ(got.psnr_db, ref.psnr_db) << "c = " << c;
        EXPECT_EQ(got.ssim, ref.ssim) << "c = " << c;
    }
    // Other factors: float rounding of the scaled pixels only (~1e-7 relative).
    for (const float c : {3.7f, 1e-3f, 12345.0f}) {
        const ImageComparison got = compareToTarget(p.target, scaled(p.result, c));
        EXPECT_NEAR(got.psnr_db, ref.psnr_db, 1e-5) << "c = " << c;
        EXPECT_NEAR(got.ssim, ref.ssim, 1e-6) << "c = " << c;
    }
}

TEST(MetricsCompareToTarget, MatchesFluxThenPsnrLinearThenSsimDisplay) {
    const Pair p = makePair();
    const double peak = maxValue(p.target);
    const double factor = sum(p.target) / sum(p.result);
    Image normalised(p.result.width, p.result.height);
    for (std::size_t i = 0; i < normalised.pixels.size(); ++i)
        normalised.pixels[i] = static_cast<float>(p.result.pixels[i] * factor);
    const ImageComparison got = compareToTarget(p.target, p.result);
    EXPECT_EQ(got.psnr_db, psnr(p.target, normalised, peak));
    EXPECT_EQ(got.ssim, ssim(encodeForDisplay(p.target, peak), encodeForDisplay(normalised, peak)));
}

TEST(MetricsCompareToTarget, ADimmerExactCopyIsPerfect) {
    const Pair p = makePair();
    const ImageComparison got = compareToTarget(p.target, scaled(p.target, 0.25f));
    EXPECT_EQ(got.psnr_db, std::numeric_limits<double>::infinity());
    EXPECT_EQ(got.ssim, 1.0);
}

TEST(MetricsCompareToTarget, BlackResultStaysBlack) {
    const Pair p = makePair();
    const Image black(p.target.width, p.target.height, 0.0f);
    const double peak = maxValue(p.target);
    const ImageComparison got = compareToTarget(p.target, black);
    EXPECT_EQ(got.psnr_db, psnr(p.target, black, peak));
    EXPECT_EQ(got.ssim, ssim(encodeForDisplay(p.target, peak), encodeForDisplay(black, peak)));
    EXPECT_TRUE(std::isfinite(got.ssim));
}

TEST(MetricsCompareToTarget, RejectsBadInput) {
    const Pair p = makePair();
    EXPECT_THROW(compareToTarget(p.target, Image(40, 31)), InputError);
    EXPECT_THROW(compareToTarget(Image(), Image()), InputError);
    EXPECT_THROW(compareToTarget(Image(40, 32, 0.0f), p.result), InputError);
    EXPECT_THROW(compareToTarget(Image(8, 8, 1.0f), Image(8, 8, 1.0f)), InputError);  // < 11x11
}

}  // namespace
}  // namespace caustic
