#include "caustic/pipeline/config/toml_reader.h"

namespace caustic::pipeline {

toml::table parseTomlFile(const std::filesystem::path& path) {
    const std::string file = path.string();
    if (!std::filesystem::exists(path)) throw InputError(file + ": no such file");
    try {
        return toml::parse_file(file);
    } catch (const toml::parse_error& e) {
        const auto& where = e.source().begin;
        throw InputError(file + ":" + std::to_string(where.line) + ":" + std::to_string(where.column) + ": " +
                         std::string(e.description()));
    }
}

void checkTables(const toml::table& root, const std::string& file, const std::set<std::string>& tables) {
    for (const auto& [key, value] : root) {
        if (!tables.count(std::string(key.str())))
            throw InputError(file + ": unknown table [" + std::string(key.str()) + "]");
        if (!value.is_table()) throw InputError(file + ": " + std::string(key.str()) + " must be a table");
    }
}

void TableReader::rejectUnknown() const {
    if (!table_) return;
    for (const auto& [key, value] : *table_)
        if (!known_.count(std::string(key.str())))
            throw InputError(file_ + ": unknown key " + name_ + "." + std::string(key.str()));
}

}  // namespace caustic::pipeline
