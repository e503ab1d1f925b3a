#include "caustic/report/wave_check_section.h"

#include <fmt/format.h>

#include <algorithm>
#include <tuple>
#include <vector>

#include "caustic/core/lens/target.h"

namespace caustic::report {

WaveCheckPictures waveCheckSection(const PatchWaveCheck& check, const std::string& prefix, bool reflective,
                                   const std::string& alternative_label) {
    WaveCheckPictures out;
    const bool alt = !check.patches.empty() && check.patches.front().alternative.has_value();
    out.section.id = "wave";
    out.section.title = "Wave optics, patch by patch";
    out.section.blocks.push_back(HtmlParagraph{fmt::format(
        "{} patches of the lens, each window lit by collimated white light and carried to the wall by scalar wave "
        "optics (the thin-element field, a Fresnel transform), from the designed surface and from the as-milled face. "
        "Light kept: the share of the window's light inside the region that holds 99 % of the designed surface's "
        "light. Mean: designed {:.3f}, as milled {:.3f}.",
        check.patches.size(), check.mean_designed_kept, check.mean_milled_kept)});
    HtmlTable table;
    table.header = {"patch", "centre (mm)", "pitch (um)", "designed kept", "as milled kept", "as milled aliased"};
    if (alt) table.header.push_back(fmt::format("as milled {}: kept", alternative_label));
    HtmlFigures figures;
    for (std::size_t k = 0; k < check.patches.size(); ++k) {
        const PatchWave& p = check.patches[k];
        table.rows.push_back(
            {{std::to_string(p.cell), fmt::format("({:.1f}, {:.1f})", p.centre_mm.x(), p.centre_mm.y()),
              fmt::format("{:.2f}", p.milled.pitch_mm * 1e3), fmt::format("{:.3f}", p.designed_kept),
              fmt::format("{:.3f}", p.milled_kept), fmt::format("{:.3f}", p.milled.aliased_share)},
             p.milled_kept < 0.7});
        if (alt) table.rows.back().cells.push_back(fmt::format("{:.3f}", p.alternative_kept));
        // The designed picture's brightest pixel is white in both.
        const float white = std::max(
            1e-30f, *std::max_element(p.designed.irradiance.pixels.begin(), p.designed.irradiance.pixels.end()));
        // (file name, caption, result, light kept)
        std::vector<std::tuple<const char*, std::string, const WaveResult*, double>> shown = {
            {"designed", "designed", &p.designed, p.designed_kept}, {"milled", "as milled", &p.milled, p.milled_kept}};
        if (p.alternative)
            shown.emplace_back("alternative", fmt::format("as milled {}", alternative_label), &*p.alternative,
                               p.alternative_kept);
        for (const auto& [which, caption, result, kept] : shown) {
            const std::string src = fmt::format("{}-{}-{}.png", prefix, p.cell, which);
            out.pictures.emplace_back(src, viewerFromWall(encodeForDisplay(result->irradiance, white), reflective));
            figures.images.push_back({src,
                                      fmt::format("Patch {}, {}: {:.3f} kept ({:.1f} x {:.1f} mm of wall)", p.cell,
                                                  caption, kept, result->wall.widthMm(), result->wall.heightMm()),
                                      200});
        }
    }
    table.rows.push_back({{"mean", "", "", fmt::format("{:.3f}", check.mean_designed_kept),
                           fmt::format("{:.3f}", check.mean_milled_kept), ""},
                          check.mean_milled_kept < 0.7});
    if (alt) table.rows.back().cells.push_back(fmt::format("{:.3f}", check.mean_alternative_kept));
    out.section.blocks.push_back(table);
    out.section.blocks.push_back(figures);
    return out;
}

std::optional<std::string> waveCheckWarning(const PatchWaveCheck& check, double threshold,
                                            const std::string& alternative_label) {
    if (check.patches.empty() || check.mean_milled_kept >= threshold) return std::nullopt;
    const std::string alt = check.patches.front().alternative
                                ? fmt::format("; {}: {:.2f}", alternative_label, check.mean_alternative_kept)
                                : std::string();
    return fmt::format(
        "Wave optics: the as-milled patches keep {:.2f} of their light in the designed spots on average (the designed "
        "surface: {:.2f}{}), under {:.2f}. The milled lens will not throw the picture sharply; see \"Wave optics, "
        "patch by patch\".",
        check.mean_milled_kept, check.mean_designed_kept, alt, threshold);
}

}  // namespace caustic::report
