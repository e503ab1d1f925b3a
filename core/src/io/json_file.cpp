#include "caustic/core/io/json_file.h"

#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"

namespace caustic {

nlohmann::json readJsonObjectFile(const std::filesystem::path& path, std::string_view what) {
    const std::string text = readInputFile(path, what, kMaxJsonBytes);
    nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) throw InputError(path.string() + ": not valid JSON (" + std::string(what) + " expected)");
    if (!j.is_object())
        throw InputError(path.string() + ": holds a JSON " + j.type_name() + ", not " + std::string(what) +
                         " (an object)");
    return j;
}

}  // namespace caustic
