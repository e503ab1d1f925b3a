#include "caustic/core/util/image.h"

#include <algorithm>
#include <cmath>

namespace caustic {

double srgbToLinear(double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); }

double linearToSrgb(double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055; }

double sum(const Image& image) {
    double s = 0.0;
    for (float v : image.pixels) s += v;
    return s;
}

float maxValue(const Image& image) {
    if (image.pixels.empty()) return 0.0f;
    return *std::max_element(image.pixels.begin(), image.pixels.end());
}

Image encodeForDisplay(const Image& linear, double white) {
    Image out(linear.width, linear.height);
    const double scale = white > 0.0 ? 1.0 / white : 0.0;
    for (std::size_t i = 0; i < linear.pixels.size(); ++i) {
        const double v = std::clamp(linear.pixels[i] * scale, 0.0, 1.0);
        out.pixels[i] = static_cast<float>(linearToSrgb(v));
    }
    return out;
}

}  // namespace caustic
