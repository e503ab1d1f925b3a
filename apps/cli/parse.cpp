#include "cli/parse.h"

#include <cmath>
#include <sstream>

#include "caustic/core/util/error.h"

namespace caustic::cli {

std::vector<double> parseNumbers(const std::string& text, std::size_t count, const std::string& flag) {
    std::vector<double> out;
    std::stringstream in(text);
    std::string item;
    auto fail = [&] {
        throw InputError(flag + " expects " + std::to_string(count) + " comma-separated numbers, got '" + text + "'");
    };
    while (std::getline(in, item, ',')) {
        std::size_t used = 0;
        double v = 0.0;
        try {
            v = std::stod(item, &used);
        } catch (const std::exception&) {
            fail();
        }
        while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
        if (used != item.size() || !std::isfinite(v)) fail();
        out.push_back(v);
    }
    if (out.size() != count || (!text.empty() && text.back() == ',')) fail();
    return out;
}

}  // namespace caustic::cli
