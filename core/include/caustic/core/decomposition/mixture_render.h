#pragma once
// Pictures of a Gaussian mixture: its light on the target's pixel grid, and its
// kernels drawn as ellipses over the target (the paper's Figure 2).

#include "caustic/core/decomposition/gaussian_mixture.h"
#include "caustic/core/lens/target.h"
#include "caustic/core/util/image.h"

namespace caustic {

// The share of the mixture's light that falls in each pixel of the target's
// grid (so the pixels sum to the share inside the target, at most 1). Each
// kernel is averaged over a pixel by widening it with the pixel's box variance
// (p^2 / 12 on each axis) and sampling at the centre, which is exact for the
// mean and covariance of the pixel-integrated kernel. Kernels are cut off at
// `cutoff` standard deviations (5: a relative error below 4e-6).
Image renderMixture(const GaussianMixture& mixture, const Target& grid, double cutoff = 5.0);

// The display-encoded target in grey, scaled up by `scale`, with every kernel's
// `sigmas`-standard-deviation ellipse drawn in colour and its mean as a dot.
RgbImage drawKernelEllipses(const GaussianMixture& mixture, const Target& target, int scale = 2, double sigmas = 1.0);

}  // namespace caustic
