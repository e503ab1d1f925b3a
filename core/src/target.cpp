#include "caustic/core/target.h"

#include <cmath>
#include <sstream>

#include "caustic/core/error.h"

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

}  // namespace caustic
