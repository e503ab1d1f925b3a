#pragma once
// Scalar wave optics over a window of the lens (docs/optics.md §8): what the rays
// cannot show (a height error of a micron is a wavelength of delay; features
// under the Fresnel zone only scatter).
//
// The window is lit by collimated light from +z with irradiance 1 (the
// aperture: amplitude 1 inside the window, 0 outside). The thin-element field
// just past the milled face is exp(i k (n - 1) T(x, y)) for a lens, exp(i k 2 T)
// for a mirror, with T read exactly as the ray tracer reads it
// (sampleTracedFaceRow). A single-FFT Fresnel transform carries it to the wall
// at D - T_c (D + T_c for a mirror; T_c the thickness at the window's centre),
// and each wavelength's intensity is splatted onto the same WallGrid the
// tracer uses, in the tracer's units (a flat slab gives 1.0; power in mm² of
// flat-face irradiance 1). White light: the mean over the wavelengths (a flat
// spectrum), at the surface's one index (no dispersion).
//
// Sampling. The transform's wall window, centred under the window's centre,
// is lambda z / dx wide; a ray from lens point x leaving with slope g lands
// (paraxially) at x + s g z from the centre (s = n - 1, or 2 for a mirror),
// and that is also where the field's local frequency puts its light. So the
// pitch must keep every landing point of the window, and the whole wall grid,
// within half that width at the shortest wavelength: dx <= lambda z / (2 L).
// The automatic pitch is the coarsest that does so (with a 20 % margin for the
// slopes between the surface's samples), at most the surface's own pitch.
// When the pitch is too coarse (given, or capped by max_samples), a sample
// whose landing point falls outside the transform's window would fold back
// onto the wall somewhere it does not belong: its light is dropped instead
// (amplitude 0), and its share is reported as aliased_share. It would have
// landed outside the computed window anyway, so it is in no spot on the wall
// grid; a figure computed with aliased_share > 0 assumes none of it comes back.

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "caustic/core/lens/surface.h"
#include "caustic/core/simulation/photon_tracer.h"
#include "caustic/core/util/image.h"

namespace caustic {

struct WaveOptions {
    Eigen::Vector2d window_origin_mm = Eigen::Vector2d::Zero();  // lower-left corner, on the surface's footprint
    Eigen::Vector2d window_size_mm = Eigen::Vector2d::Zero();    // > 0 each way, inside the footprint
    std::vector<double> wavelengths_nm = {450.0, 500.0, 550.0, 600.0, 650.0};  // equal power each
    double pitch_mm = 0.0;   // sample pitch on the lens; 0: automatic (see above)
    int max_samples = 4096;  // samples of the transform per side (memory: 8 bytes each, per thread)
    double distance_mm = std::numeric_limits<double>::quiet_NaN();  // flat face to wall; NaN or <= 0: the surface's
    WallGrid wall;  // the wall pixels; nx = ny = 0: where the window's rays land, grown by 1 mm
    SurfaceNormals normals = SurfaceNormals::smooth;  // how T is read between samples, as the tracer does
};

struct WaveResult {
    Image irradiance;  // white light on `wall`, the tracer's units
    WallGrid wall;
    double distance_mm = 0.0;          // flat face to wall
    double pitch_mm = 0.0;             // sample pitch used
    double required_pitch_mm = 0.0;    // the coarsest pitch that carries every slope of the window
    int samples_x = 0, samples_y = 0;  // samples of the window
    int fft_x = 0, fft_y = 0;          // transform size (zero-padded for a fine enough wall pitch)
    double window_power_mm2 = 0.0;     // the light through the window (its area)
    double on_wall_power_mm2 = 0.0;    // of which on the wall grid (mean over the wavelengths)
    double aliased_share = 0.0;        // of the window's light, dropped because the pitch could not carry it
    double seconds = 0.0;
};

// The finest wall pixel (mm) that a window `width_mm` across reaches within the
// transform's cap at every one of `options`' wavelengths, the wall at `distance_mm`:
// the zero padding needs 2 lambda D / (pitch x pixel) samples and the pitch is at
// least width / max_samples, so 2 lambda_max D / width always fits (with 10 % room
// for the transform's sizes).
double finestWallPixelMm(const WaveOptions& options, double width_mm, double distance_mm);

// Throws InputError (one line) for a surface checkSurface() rejects, a window
// that is empty or not inside the footprint, no wavelength or one that is not
// positive and finite, a negative pitch, a distance that does not clear the
// lens, a bad wall grid, or a transform that would need more than max_samples
// per side to reach the wall grid's pixel (too fine a wall pixel for the window).
WaveResult propagateWave(const Surface& surface, const WaveOptions& options);

}  // namespace caustic
