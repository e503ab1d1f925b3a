#pragma once
// A self-contained HTML page: inline CSS, pictures referenced by relative
// paths (PNG or SVG beside the page), no network, no external script or style.
// One small inline script checks, once the page has loaded, that every picture
// decoded (img.complete && img.naturalWidth > 0) and writes the result into the
// page (the #image-check paragraph and data-images on <body>), so people and
// a headless browser see the same answer.

#include <string>
#include <variant>
#include <vector>

namespace caustic::report {

struct HtmlImage {
    std::string src;      // relative to the page, e.g. "design/caustic.png"
    std::string caption;  // under the picture
    int width_px = 0;     // shown width; 0: the picture's own, at most the column
};

struct HtmlParagraph {
    std::string text;  // plain text (escaped)
};

// A row of pictures side by side.
struct HtmlFigures {
    std::vector<HtmlImage> images;
};

struct HtmlRow {
    std::vector<std::string> cells;  // plain text (escaped)
    bool bad = false;                // shown as a warning
};

struct HtmlTable {
    std::vector<std::string> header;
    std::vector<HtmlRow> rows;
};

using HtmlBlock = std::variant<HtmlParagraph, HtmlFigures, HtmlTable>;

struct HtmlSection {
    std::string id;  // anchor (letters, digits, '-')
    std::string title;
    std::vector<HtmlBlock> blocks;
};

struct HtmlReport {
    std::string title;
    std::string subtitle;
    std::vector<std::string> warnings;  // shown at the top, each in a box
    std::vector<HtmlSection> sections;  // with a table of contents
    std::string footer;
};

// The page. Throws InputError for a picture source that is absolute, leaves the
// page's directory (".."), or names a network (a scheme such as http:).
std::string renderHtml(const HtmlReport& report);

// Every picture the page shows, in order.
std::vector<std::string> imageSources(const HtmlReport& report);

}  // namespace caustic::report
