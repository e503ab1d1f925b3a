#pragma once
// A single-channel floating-point image, and the sRGB transfer function.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace caustic {

// Row-major, row 0 at the top of the picture. What the values mean is up to the
// producer: linear luminance after loading, display-encoded values in [0, 1]
// before writing, irradiance after simulation.
struct Image {
    int width = 0;
    int height = 0;
    std::vector<float> pixels;

    Image() = default;
    Image(int w, int h, float fill = 0.0f) : width(w), height(h), pixels(static_cast<std::size_t>(w) * h, fill) {}

    float& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * width + x]; }
    float at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
    bool empty() const { return width <= 0 || height <= 0; }
};

// An 8-bit RGB picture for people (overlays, previews): row-major, 3 bytes a pixel.
struct RgbImage {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> rgb;

    RgbImage() = default;
    RgbImage(int w, int h) : width(w), height(h), rgb(static_cast<std::size_t>(w) * h * 3, 0) {}
};

// IEC 61966-2-1 sRGB transfer function, on values in [0, 1].
double srgbToLinear(double encoded);
double linearToSrgb(double linear);

// Rec. 709 / sRGB primaries: relative luminance of linear RGB.
inline double luminanceFromLinearRgb(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }

// Sum of all pixels, in double.
double sum(const Image& image);
// Largest pixel value (0 for an empty image).
float maxValue(const Image& image);

// Display encoding: value / white, clamped to [0, 1], then sRGB-encoded.
Image encodeForDisplay(const Image& linear, double white);

}  // namespace caustic
