#pragma once
// Reading the project's TOML files (jobs, materials, machines, tools, stock)
// strictly: every error is one InputError that names the file, and the key or
// the line, and a typo in a key or a table never passes silently.

#include <toml++/toml.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "caustic/core/util/error.h"

namespace caustic::pipeline {

// Parses a whole file. Throws InputError "FILE: no such file" or
// "FILE:LINE:COLUMN: what" for a syntax error; also for a path that is not a
// regular file, more than kMaxConfigBytes (user_files.h), or tables nested
// deeper than kMaxTomlDepth (checked before parsing).
toml::table parseTomlFile(const std::filesystem::path& path);

// How deep the tables and arrays of a TOML text nest, from its characters
// alone (headers, dotted keys, inline tables and arrays; strings and comments
// skipped): at least as deep as what a parser would build from it.
int tomlNestingDepth(std::string_view text);
inline constexpr int kMaxTomlDepth = 32;

// The root may hold only `tables`, and each must be a table.
void checkTables(const toml::table& root, const std::string& file, const std::set<std::string>& tables);

// Reads the keys of one table, remembering which it was asked for so that
// rejectUnknown() can refuse the rest. A null table (absent from the file)
// reads nothing and leaves every value as given.
class TableReader {
  public:
    TableReader(const toml::table* table, std::string file, std::string name)
        : table_(table), file_(std::move(file)), name_(std::move(name)) {}

    // Replaces `out` with the key's value if present and returns whether it was;
    // throws InputError for a value of the wrong type, an integer out of T's
    // range, or a number that is not finite.
    template <class T>
    bool read(const char* key, T& out) {
        known_.insert(key);
        if (!table_) return false;
        const toml::node* node = table_->get(key);
        if (!node) return false;
        const std::string where = file_ + ": " + name_ + "." + key;
        if constexpr (std::is_same_v<T, std::string>) {
            if (!node->is_string()) throw InputError(where + " must be a string");
            out = node->as_string()->get();
        } else if constexpr (std::is_same_v<T, bool>) {
            if (!node->is_boolean()) throw InputError(where + " must be true or false");
            out = node->as_boolean()->get();
        } else if constexpr (std::is_same_v<T, std::vector<double>>) {
            const toml::array* a = node->as_array();
            if (!a) throw InputError(where + " must be an array of numbers");
            std::vector<double> v;
            for (const toml::node& e : *a) {
                if (!e.is_number()) throw InputError(where + " must be an array of numbers");
                v.push_back(e.is_integer() ? static_cast<double>(e.as_integer()->get()) : e.as_floating_point()->get());
                if (!std::isfinite(v.back())) throw InputError(where + " must hold finite numbers");
            }
            out = std::move(v);
        } else if constexpr (std::is_integral_v<T>) {
            if (!node->is_integer()) throw InputError(where + " must be an integer");
            const std::int64_t v = node->as_integer()->get();
            const bool below =
                std::is_signed_v<T> ? v < static_cast<std::int64_t>(std::numeric_limits<T>::min()) : v < 0;
            const bool above =
                v > 0 && static_cast<std::uint64_t>(v) > static_cast<std::uint64_t>(std::numeric_limits<T>::max());
            if (below || above) throw InputError(where + " is out of range: " + std::to_string(v));
            out = static_cast<T>(v);
        } else {
            static_assert(std::is_floating_point_v<T>, "read a string, bool, integer, floating-point value or numbers");
            if (!node->is_number()) throw InputError(where + " must be a number");
            const double v =
                node->is_integer() ? static_cast<double>(node->as_integer()->get()) : node->as_floating_point()->get();
            if (!std::isfinite(v)) throw InputError(where + " must be finite");
            out = static_cast<T>(v);
        }
        return true;
    }

    // Throws InputError naming the first key of the table that was never read.
    void rejectUnknown() const;

  private:
    const toml::table* table_;
    std::string file_, name_;
    std::set<std::string> known_;
};

}  // namespace caustic::pipeline
