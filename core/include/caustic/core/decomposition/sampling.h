#pragma once
// Points drawn on the wall with density proportional to the target's light.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "caustic/core/lens/target.h"

namespace caustic {

// Draws exactly `n` points on the wall with density proportional to the target's
// linear luminance. Pixel counts are stratified (systematic sampling over the
// pixels' cumulative light with one random offset: each pixel gets the floor or
// the ceiling of its expected count), and each point is jittered uniformly inside
// its pixel, never at the centre. Points come out in raster order (top row first),
// which keeps later passes over them spatially coherent. The same seed gives the
// same bits. Throws InputError if n < 1.
std::vector<Eigen::Vector2f> sampleTarget(const Target& target, std::int64_t n, std::uint64_t seed);

// Every (size / count)-th point, evenly spread over the sequence: because the
// samples are stratified and in raster order, this is again a stratified sample.
std::vector<Eigen::Vector2f> strideSubsample(const std::vector<Eigen::Vector2f>& points, std::int64_t count);

}  // namespace caustic
