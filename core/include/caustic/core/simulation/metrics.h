#pragma once
// Image quality metrics for comparing a simulated caustic with its target
// (docs/optics.md section 7). The SSIM is a deliberate copy of scikit-image 0.19's
// structural_similarity, so our numbers can be checked against a reference
// implementation (tests/fixtures/make_metric_fixtures.py).

#include "caustic/core/util/image.h"

namespace caustic {

// Peak signal-to-noise ratio in dB: 10·log10(peak² / MSE), on the values as
// given, MSE accumulated in double. +infinity when the images are identical.
// Throws InputError if the sizes differ or are empty, or if peak <= 0.
double psnr(const Image& reference, const Image& test, double peak);

// Mean structural similarity (Wang et al. 2004), computed the way
// skimage.metrics.structural_similarity(a, b, gaussian_weights=True,
// sigma=1.5, use_sample_covariance=False, data_range=1) does: 11-tap Gaussian
// window (sigma 1.5, truncated at 3.5 sigma), 'reflect' borders, K1 = 0.01,
// K2 = 0.03, L = 1, and the mean taken over the SSIM map with a 5-pixel strip
// dropped on every side. Values are expected in [0, 1] (display-encoded).
// Throws InputError if the sizes differ or either side is smaller than 11.
double ssim(const Image& a, const Image& b);

struct ImageComparison {
    double psnr_db;  // linear values, peak = the target's maximum
    double ssim;     // display-encoded values
};

// docs/optics.md section 7: rescale `result_linear` to the target's total flux
// (an all-zero result stays zero), then PSNR on linear values with peak = the
// target's maximum, and SSIM on both images display-encoded with that maximum
// as white. Throws InputError if the sizes differ or the target has no
// positive pixel.
ImageComparison compareToTarget(const Image& target_linear, const Image& result_linear);

}  // namespace caustic
