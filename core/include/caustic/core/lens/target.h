#pragma once
// The target: a picture laid on the wall with a physical size.

#include <Eigen/Core>

#include "caustic/core/io/image_io.h"
#include "caustic/core/util/image.h"

namespace caustic {

// Linear luminance on a rectangle of the wall, in the optics frame: pixel
// (col, row) covers x in origin.x + [col, col + 1] * pixel_mm and, because image
// row 0 is the top of the picture (+y on the wall),
// y in origin.y + height_mm - [row + 1, row] * pixel_mm. Pixels are square.
struct Target {
    Image image;
    double width_mm = 0.0;
    double height_mm = 0.0;
    Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero();  // bottom-left corner on the wall

    double pixelMm() const { return width_mm / image.width; }
    // Wall position of the lower-left corner of a pixel.
    Eigen::Vector2d pixelCornerMm(int col, int row) const {
        const double p = pixelMm();
        return origin_mm + Eigen::Vector2d(col * p, height_mm - (row + 1) * p);
    }
    // Wall position of a pixel's centre.
    Eigen::Vector2d pixelCentreMm(int col, int row) const {
        const double p = pixelMm();
        return pixelCornerMm(col, row) + Eigen::Vector2d(0.5 * p, 0.5 * p);
    }
};

// A target picture is compared with its caustic by SSIM, whose window is 11
// pixels (metrics.h): a smaller picture is refused as it is loaded, not after
// the design. The options to load one with.
inline constexpr int kMinTargetSidePx = 11;
inline ImageLoadOptions targetImageOptions() {
    ImageLoadOptions o;
    o.min_side_px = kMinTargetSidePx;
    o.why_min_side = "a target is compared with its caustic over an 11-pixel window";
    return o;
}

// Lays `image` on the wall `width_mm` wide (its height follows from the aspect
// ratio) with its lower-left corner at `origin_mm`. Throws InputError for a
// non-positive or non-finite width, an empty image, or one without light
// (all black, or no finite positive pixel).
Target makeTarget(Image image, double width_mm, Eigen::Vector2d origin_mm = Eigen::Vector2d::Zero());

// The wall as a person facing it sees it, and back. A lens throws its picture
// onto a wall beyond it (z = -D): facing that wall from the lens's side one
// looks along -z with +y up, so +x is on the right, as a Target lays a
// picture. A mirror throws it back onto a wall at z = +D: facing that wall one
// looks along +z, so +x is on the left. A mirror's target is therefore laid
// mirrored in x, and its wall pictures are mirrored back before anyone sees
// them. For a lens both are the identity; each is the other's inverse.
Image wallFromViewer(Image picture, bool reflective);
Image viewerFromWall(Image wall, bool reflective);
RgbImage viewerFromWall(RgbImage wall, bool reflective);

}  // namespace caustic
