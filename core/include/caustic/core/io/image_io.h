#pragma once
// Reading pictures into linear luminance; writing PNGs.

#include <cstdint>
#include <filesystem>
#include <string>

#include "caustic/core/util/image.h"

namespace caustic {

struct ImageLoadOptions {
    // Refuse images with more pixels than this, from the header, before
    // allocating anything (a 10^5 x 10^5 header would otherwise ask for 40 GB).
    std::int64_t max_pixels = 100'000'000;
    // Refuse images narrower or shorter than this, also from the header (a
    // target must be at least the SSIM window: kMinTargetSidePx in target.h).
    int min_side_px = 1;
    std::string why_min_side;  // said in the message
};

// Loads a PNG (1-16 bit; grey, grey+alpha, palette, RGB, RGBA) or a JPEG and
// decodes it to linear relative luminance in [0, 1]: the sRGB transfer function,
// then Y = 0.2126 R + 0.7152 G + 0.0722 B. Alpha composites over black (a
// transparent pixel sends no light). Throws InputError naming the file for a
// missing, unreadable, truncated, zero-size, undersized or oversized image, and
// for a path that is not a regular file (user_files.h).
Image loadLuminance(const std::filesystem::path& path, const ImageLoadOptions& options = {});

// PNG encoders, in memory. Values are display-encoded in [0, 1] (clamped).
// pixels_per_mm > 0 records the physical scale (pHYs, in pixels per metre), so
// that the picture prints at 1:1; 0: none. Throws InputError outside [0, 1e6].
std::string encodePngGrey8(const Image& display, double pixels_per_mm = 0.0);
std::string encodePngGrey16(const Image& display);
std::string encodePngRgb8(const RgbImage& image);

// Encode and write atomically.
void writePngGrey8(const std::filesystem::path& path, const Image& display, double pixels_per_mm = 0.0);
void writePngGrey16(const std::filesystem::path& path, const Image& display);
void writePngRgb8(const std::filesystem::path& path, const RgbImage& image);

}  // namespace caustic
