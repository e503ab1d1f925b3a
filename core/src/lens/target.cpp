#include "caustic/core/lens/target.h"

#include <cmath>
#include <sstream>
#include <utility>
#include <vector>

#include "caustic/core/util/error.h"

namespace caustic {

Target makeTarget(Image image, double width_mm, Eigen::Vector2d origin_mm) {
    if (!(width_mm > 0.0) || !std::isfinite(width_mm)) {
        std::ostringstream msg;
        msg << "target width must be a positive number of mm, got " << width_mm;
        throw InputError(msg.str());
    }
    if (image.empty()) throw InputError("target image has zero size");
    double total = 0.0;
    for (float& v : image.pixels) {
        if (!std::isfinite(v) || v < 0.0f) v = 0.0f;  // no light where the value is meaningless
        total += v;
    }
    if (!(total > 0.0)) throw InputError("target image is all black: there is no light to place");
    Target t;
    t.width_mm = width_mm;
    t.height_mm = width_mm * image.height / image.width;
    t.origin_mm = origin_mm;
    t.image = std::move(image);
    return t;
}

namespace {

template <class Pixel>
void mirrorRows(std::vector<Pixel>& pixels, int width, int height, int channels) {
    for (int y = 0; y < height; ++y) {
        Pixel* row = pixels.data() + static_cast<std::size_t>(y) * width * channels;
        for (int a = 0, b = width - 1; a < b; ++a, --b)
            for (int k = 0; k < channels; ++k) std::swap(row[a * channels + k], row[b * channels + k]);
    }
}

}  // namespace

Image wallFromViewer(Image picture, bool reflective) {
    if (reflective) mirrorRows(picture.pixels, picture.width, picture.height, 1);
    return picture;
}

Image viewerFromWall(Image wall, bool reflective) { return wallFromViewer(std::move(wall), reflective); }

RgbImage viewerFromWall(RgbImage wall, bool reflective) {
    if (reflective) mirrorRows(wall.rgb, wall.width, wall.height, 3);
    return wall;
}

}  // namespace caustic
