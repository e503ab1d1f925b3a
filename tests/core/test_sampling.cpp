// Sampling the target: exact counts, density that matches the image, jitter,
// and seeds.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "caustic/core/decomposition/sampling.h"
#include "caustic/core/util/error.h"

namespace caustic {
namespace {

// A 24 x 16 image with a ramp, a dark band and a bright spot.
Target rampTarget() {
    Image img(24, 16);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) img.at(x, y) = (y == 5) ? 0.0f : 0.05f + 0.04f * x;
    img.at(20, 12) = 3.0f;
    return makeTarget(img, 48.0);  // 2 mm pixels
}

// Per-pixel counts of the samples.
std::vector<std::int64_t> histogram(const Target& t, const std::vector<Eigen::Vector2f>& pts) {
    std::vector<std::int64_t> h(t.image.pixels.size(), 0);
    const double p = t.pixelMm();
    for (const auto& q : pts) {
        const int col = static_cast<int>(std::floor((q.x() - t.origin_mm.x()) / p));
        const int row = static_cast<int>(std::floor((t.origin_mm.y() + t.height_mm - q.y()) / p));
        EXPECT_TRUE(col >= 0 && col < t.image.width && row >= 0 && row < t.image.height) << q.transpose();
        h[static_cast<std::size_t>(row) * t.image.width + col]++;
    }
    return h;
}

TEST(Sampling, ExactCountEveryPixelWithinOneOfItsExpectation) {
    const Target t = rampTarget();
    const double total = sum(t.image);
    for (std::int64_t n : {1000, 123457, 1000000}) {
        const auto pts = sampleTarget(t, n, 7);
        ASSERT_EQ(static_cast<std::int64_t>(pts.size()), n);
        const auto h = histogram(t, pts);
        for (std::size_t i = 0; i < h.size(); ++i) {
            const double expected = n * t.image.pixels[i] / total;
            EXPECT_LT(std::abs(h[i] - expected), 1.0) << "pixel " << i << " n " << n;
            if (t.image.pixels[i] == 0.0f) {
                EXPECT_EQ(h[i], 0) << "a dark pixel got samples";
            }
        }
    }
}

TEST(Sampling, HistogramErrorFallsAsNGrows) {
    const Target t = rampTarget();
    const double total = sum(t.image);
    double previous = 1e9;
    for (std::int64_t n : {2000, 20000, 200000, 2000000}) {
        const auto h = histogram(t, sampleTarget(t, n, 3));
        double l1 = 0.0;  // relative L1 distance between the sampled and the image density
        for (std::size_t i = 0; i < h.size(); ++i) l1 += std::abs(double(h[i]) / n - t.image.pixels[i] / total);
        EXPECT_LT(l1, previous * 0.5) << "n = " << n;  // stratified: falls like 1/n, so 10x n must at least halve it
        previous = l1;
    }
    EXPECT_LT(previous, 1e-3);
}

TEST(Sampling, JitteredInsidePixelsNeverAtCentres) {
    const Target t = rampTarget();
    const auto pts = sampleTarget(t, 50000, 11);
    const double p = t.pixelMm();
    // Offsets inside the pixel are spread over the whole pixel: their mean is
    // the centre and their variance that of a uniform, p^2 / 12.
    double sx = 0, sxx = 0;
    int at_centre = 0;
    for (const auto& q : pts) {
        const double fx = q.x() / p - std::floor(q.x() / p);
        sx += fx;
        sxx += (fx - 0.5) * (fx - 0.5);
        at_centre += std::abs(fx - 0.5) < 1e-6;
    }
    EXPECT_NEAR(sx / pts.size(), 0.5, 0.01);
    EXPECT_NEAR(sxx / pts.size(), 1.0 / 12.0, 0.003);
    EXPECT_LT(at_centre, 5);  // a centred sampler would put all 50000 there
}

TEST(Sampling, ImageRowZeroIsTheTopOfTheWall) {
    Image img(2, 2, 0.0f);
    img.at(0, 0) = 1.0f;  // top-left only
    const Target t = makeTarget(img, 10.0);
    for (const auto& q : sampleTarget(t, 1000, 1)) {
        EXPECT_LT(q.x(), 5.0f);
        EXPECT_GT(q.y(), 5.0f);  // the top of the picture is +y
    }
}

TEST(Sampling, SameSeedSameBitsDifferentSeedDifferentSamples) {
    const Target t = rampTarget();
    const auto a = sampleTarget(t, 100000, 42), b = sampleTarget(t, 100000, 42), c = sampleTarget(t, 100000, 43);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])));
    std::size_t same = 0;
    for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == c[i];
    EXPECT_LT(same, a.size() / 1000);
}

TEST(Sampling, StrideSubsampleIsSpreadOverTheSequence) {
    std::vector<Eigen::Vector2f> pts;
    for (int i = 0; i < 1000; ++i) pts.emplace_back(float(i), 0.0f);
    const auto sub = strideSubsample(pts, 10);
    ASSERT_EQ(sub.size(), 10u);
    for (int k = 0; k < 10; ++k) EXPECT_EQ(sub[k].x(), 50.0f + 100.0f * k);
    EXPECT_EQ(strideSubsample(pts, 5000).size(), 1000u);
}

TEST(SamplingBadInput, NoLightOrNoSamples) {
    EXPECT_THROW(makeTarget(Image(4, 4, 0.0f), 10.0), InputError);
    Image nan(2, 2, std::nanf(""));
    EXPECT_THROW(makeTarget(nan, 10.0), InputError);
    EXPECT_THROW(makeTarget(Image(4, 4, 1.0f), 0.0), InputError);
    EXPECT_THROW(makeTarget(Image(), 10.0), InputError);
    EXPECT_THROW(sampleTarget(makeTarget(Image(4, 4, 1.0f), 10.0), 0, 1), InputError);
}

}  // namespace
}  // namespace caustic
