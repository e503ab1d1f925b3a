#pragma once
// The report's section for the wave-optics check of the as-milled face
// (core/simulation/patch_wave_check.h): each sampled patch's wall picture from
// the designed surface beside the as-milled one, the light each keeps in the
// designed spot, their means, and the warning when the as-milled mean is low.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "caustic/core/simulation/patch_wave_check.h"
#include "caustic/core/util/image.h"
#include "caustic/report/html_report.h"

namespace caustic::report {

struct WaveCheckPictures {
    HtmlSection section;
    // The pictures the section shows, to be written by the caller: the path
    // relative to the page (prefix + "-CELL-designed.png", "-CELL-milled.png")
    // and the 8-bit picture (display-encoded, as someone facing the wall sees it).
    std::vector<std::pair<std::string, Image>> pictures;
};

// `prefix` e.g. "report/wave"; each patch's pictures share the designed
// picture's white, so that light missing from the as-milled one shows. Patches
// with an alternative face get its column, named by `alternative_label` (e.g.
// "with a continuous Z"), and a third picture, prefix + "-CELL-alternative.png".
WaveCheckPictures waveCheckSection(const PatchWaveCheck& check, const std::string& prefix, bool reflective,
                                   const std::string& alternative_label = "an alternative face");

// The warning for the top of the report when the as-milled mean is under
// `threshold` (0.7: docs/optics.md §8's lattice paths keep 0.8 to 0.9), else none;
// it says the alternative's mean too, if the patches have one.
std::optional<std::string> waveCheckWarning(const PatchWaveCheck& check, double threshold = 0.7,
                                            const std::string& alternative_label = "an alternative face");

}  // namespace caustic::report
