#include "caustic/core/simulation/metrics.h"

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "caustic/core/util/error.h"

namespace caustic {
namespace {

std::string sizeText(const Image& image) { return std::to_string(image.width) + "x" + std::to_string(image.height); }

void requireSameSize(const char* what, const Image& a, const Image& b) {
    if (a.width != b.width || a.height != b.height)
        throw InputError(std::string(what) + ": image sizes differ (" + sizeText(a) + " vs " + sizeText(b) + ")");
    if (a.empty())
        throw InputError(std::string(what) + ": images are empty (" + sizeText(a) + " vs " + sizeText(b) + ")");
}

// Window parameters of skimage's structural_similarity with gaussian_weights:
// truncate = 3.5 gives radius int(3.5 * 1.5 + 0.5) = 5, an 11-tap window.
constexpr double kSigma = 1.5;
constexpr double kTruncate = 3.5;
constexpr int kRadius = static_cast<int>(kTruncate * kSigma + 0.5);
constexpr int kTaps = 2 * kRadius + 1;
static_assert(kRadius == 5 && kTaps == 11);

// scipy.ndimage._gaussian_kernel1d: exp(-0.5 / sigma² · x²), normalised. The
// normalising sum follows numpy's pairwise summation for 8 <= n <= 128 (eight
// partial sums, then the tail) so the taps match scipy's to the last bit.
std::array<double, kTaps> gaussianTaps() {
    std::array<double, kTaps> w{};
    const double factor = -0.5 / (kSigma * kSigma);
    for (int i = 0; i < kTaps; ++i) {
        const double x = i - kRadius;
        w[i] = std::exp(factor * (x * x));
    }
    static_assert(kTaps >= 8 && kTaps < 16);
    double total = ((w[0] + w[1]) + (w[2] + w[3])) + ((w[4] + w[5]) + (w[6] + w[7]));
    for (int i = 8; i < kTaps; ++i) total += w[i];
    for (double& v : w) v /= total;
    return w;
}

// scipy.ndimage mode 'reflect' (half-sample symmetric: d c b a | a b c d |
// d c b a); the edge pixel is repeated. Looped so it is right for any length,
// though ssim() only ever needs one bounce (n >= 11, radius 5). The mode only
// shapes the 5-pixel strip that ssim() crops away (crop = filter radius, so
// every kept window lies inside the image); it is kept for fidelity anyway.
int reflectIndex(int i, int n) {
    while (i < 0 || i >= n) i = i < 0 ? -i - 1 : 2 * n - i - 1;
    return i;
}

// scipy.ndimage.gaussian_filter on a row-major height x width array: axis 0
// (down the columns) first, then axis 1 (along the rows), in double. Each
// output is summed the way scipy's NI_Correlate1D does for a symmetric kernel:
// the centre tap, then the pairs (x[-j] + x[+j]) · w[j] from the outside in.
std::vector<double> gaussianFilter(const std::vector<double>& in, int width, int height) {
    static const std::array<double, kTaps> w = gaussianTaps();
    const double* centre = w.data() + kRadius;
    std::vector<double> tmp(in.size());
    std::vector<double> out(in.size());
    const auto idx = [width](int x, int y) { return static_cast<std::size_t>(y) * width + x; };

    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            double acc = in[idx(x, y)] * centre[0];
            for (int j = kRadius; j >= 1; --j)
                acc += (in[idx(x, reflectIndex(y - j, height))] + in[idx(x, reflectIndex(y + j, height))]) * centre[-j];
            tmp[idx(x, y)] = acc;
        }
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            double acc = tmp[idx(x, y)] * centre[0];
            for (int j = kRadius; j >= 1; --j)
                acc += (tmp[idx(reflectIndex(x - j, width), y)] + tmp[idx(reflectIndex(x + j, width), y)]) * centre[-j];
            out[idx(x, y)] = acc;
        }
    return out;
}

}  // namespace

double psnr(const Image& reference, const Image& test, double peak) {
    requireSameSize("psnr", reference, test);
    if (!(peak > 0.0) || !std::isfinite(peak))
        throw InputError("psnr: peak must be positive and finite, got " + std::to_string(peak));
    double sse = 0.0;
    for (std::size_t i = 0; i < reference.pixels.size(); ++i) {
        const double d = static_cast<double>(reference.pixels[i]) - test.pixels[i];
        sse += d * d;
    }
    const double mse = sse / static_cast<double>(reference.pixels.size());
    // Identical images: no noise, infinitely good (skimage divides by zero).
    if (mse == 0.0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10((peak * peak) / mse);
}

double ssim(const Image& a, const Image& b) {
    requireSameSize("ssim", a, b);
    // skimage refuses images smaller than its window, and so do we: there
    // would be nothing left of the map after the border crop.
    if (a.width < kTaps || a.height < kTaps)
        throw InputError("ssim: images must be at least " + std::to_string(kTaps) + "x" + std::to_string(kTaps) +
                         ", got " + sizeText(a));

    const int w = a.width;
    const int h = a.height;
    const std::size_t n = a.pixels.size();
    std::vector<double> x(n), y(n), xx(n), yy(n), xy(n);
    for (std::size_t i = 0; i < n; ++i) {
        x[i] = a.pixels[i];
        y[i] = b.pixels[i];
        xx[i] = x[i] * x[i];
        yy[i] = y[i] * y[i];
        xy[i] = x[i] * y[i];
    }
    const std::vector<double> ux = gaussianFilter(x, w, h);
    const std::vector<double> uy = gaussianFilter(y, w, h);
    const std::vector<double> uxx = gaussianFilter(xx, w, h);
    const std::vector<double> uyy = gaussianFilter(yy, w, h);
    const std::vector<double> uxy = gaussianFilter(xy, w, h);

    // Display-encoded values: data range L = 1. Population (co)variances,
    // E[x²] - E[x]², as Wang et al. and skimage with use_sample_covariance=False.
    constexpr double kK1 = 0.01, kK2 = 0.03, kRange = 1.0;
    constexpr double kC1 = (kK1 * kRange) * (kK1 * kRange);
    constexpr double kC2 = (kK2 * kRange) * (kK2 * kRange);

    // Mean over the map without the 5-pixel strip on each side, where the
    // window reaches past the edge: what remains does not depend on how the
    // border is extended. Summed row by row so long
    // rows don't lose precision against a large running total.
    double total = 0.0;
    for (int row = kRadius; row < h - kRadius; ++row) {
        double rowSum = 0.0;
        for (int col = kRadius; col < w - kRadius; ++col) {
            const std::size_t i = static_cast<std::size_t>(row) * w + col;
            const double vx = uxx[i] - ux[i] * ux[i];
            const double vy = uyy[i] - uy[i] * uy[i];
            const double vxy = uxy[i] - ux[i] * uy[i];
            const double a1 = 2.0 * ux[i] * uy[i] + kC1;
            const double a2 = 2.0 * vxy + kC2;
            const double b1 = ux[i] * ux[i] + uy[i] * uy[i] + kC1;
            const double b2 = vx + vy + kC2;
            rowSum += (a1 * a2) / (b1 * b2);
        }
        total += rowSum;
    }
    const double count = static_cast<double>(w - 2 * kRadius) * (h - 2 * kRadius);
    return total / count;
}

ImageComparison compareToTarget(const Image& target_linear, const Image& result_linear) {
    requireSameSize("compareToTarget", target_linear, result_linear);
    const double targetMax = maxValue(target_linear);
    if (!(targetMax > 0.0))
        throw InputError("compareToTarget: the target has no positive pixel (maximum " + std::to_string(targetMax) +
                         ")");

    // Same total flux, so the comparison is about where the light goes, not
    // how much of it the simulation traced. A black result cannot be scaled
    // and stays black.
    const double resultTotal = sum(result_linear);
    const double scale = resultTotal != 0.0 ? sum(target_linear) / resultTotal : 1.0;
    Image scaled(result_linear.width, result_linear.height);
    for (std::size_t i = 0; i < scaled.pixels.size(); ++i)
        scaled.pixels[i] = static_cast<float>(result_linear.pixels[i] * scale);

    ImageComparison out{};
    out.psnr_db = psnr(target_linear, scaled, targetMax);
    out.ssim = ssim(encodeForDisplay(target_linear, targetMax), encodeForDisplay(scaled, targetMax));
    return out;
}

}  // namespace caustic
