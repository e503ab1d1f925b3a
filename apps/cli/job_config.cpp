#include "cli/job_config.h"

#include <toml++/toml.h>

#include <limits>
#include <set>
#include <string>

#include "caustic/core/error.h"

namespace caustic::cli {
namespace {

class TableReader {
  public:
    TableReader(const toml::table& table, std::string file, std::string name)
        : table_(table), file_(std::move(file)), name_(std::move(name)) {}

    template <class T>
    void read(const char* key, T& out) {
        known_.insert(key);
        const toml::node* node = table_.get(key);
        if (!node) return;
        const std::string where = file_ + ": " + name_ + "." + key;
        if constexpr (std::is_same_v<T, std::string>) {
            if (!node->is_string()) throw InputError(where + " must be a string");
            out = node->as_string()->get();
        } else if constexpr (std::is_same_v<T, bool>) {
            if (!node->is_boolean()) throw InputError(where + " must be true or false");
            out = node->as_boolean()->get();
        } else if constexpr (std::is_integral_v<T>) {
            if (!node->is_integer()) throw InputError(where + " must be an integer");
            const std::int64_t v = node->as_integer()->get();
            if (v < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
                (v > 0 && static_cast<std::uint64_t>(v) > static_cast<std::uint64_t>(std::numeric_limits<T>::max())))
                throw InputError(where + " is out of range: " + std::to_string(v));
            out = static_cast<T>(v);
        } else {
            if (!node->is_number()) throw InputError(where + " must be a number");
            out = node->is_integer() ? static_cast<double>(node->as_integer()->get()) : node->as_floating_point()->get();
        }
    }

    void rejectUnknown() const {
        for (const auto& [key, value] : table_)
            if (!known_.count(std::string(key.str())))
                throw InputError(file_ + ": unknown key " + name_ + "." + std::string(key.str()));
    }

  private:
    const toml::table& table_;
    std::string file_, name_;
    std::set<std::string> known_;
};

}  // namespace

void applyJobFile(const std::filesystem::path& path, DecomposeOptions& o) {
    const std::string file = path.string();
    toml::table root;
    try {
        root = toml::parse_file(file);
    } catch (const toml::parse_error& e) {
        const auto& where = e.source().begin;
        throw InputError(file + ":" + std::to_string(where.line) + ":" + std::to_string(where.column) + ": " +
                         std::string(e.description()));
    }
    static const std::set<std::string> kTables = {"job", "target", "decompose"};
    for (const auto& [key, value] : root) {
        if (!kTables.count(std::string(key.str()))) throw InputError(file + ": unknown table [" + std::string(key.str()) + "]");
        if (!value.is_table()) throw InputError(file + ": " + std::string(key.str()) + " must be a table");
    }
    if (const toml::table* job = root["job"].as_table()) {
        TableReader r(*job, file, "job");
        std::string description;  // for people; read to check its type
        r.read("description", description);
        r.rejectUnknown();
    }
    if (const toml::table* target = root["target"].as_table()) {
        TableReader r(*target, file, "target");
        r.read("width_mm", o.width_mm);
        r.rejectUnknown();
    }
    if (const toml::table* d = root["decompose"].as_table()) {
        TableReader r(*d, file, "decompose");
        r.read("gaussians", o.gaussians);
        r.read("samples", o.samples);
        r.read("iterations", o.iterations);
        r.read("seed", o.seed);
        r.read("isotropic", o.isotropic);
        r.read("cutoff", o.cutoff);
        r.read("eigenvalue_floor_px2", o.eigenvalue_floor_px2);
        r.read("ccvt_points_per_site", o.ccvt_points_per_site);
        r.read("ccvt_max_points", o.ccvt_max_points);
        r.read("ccvt_max_iterations", o.ccvt_max_iterations);
        r.read("ccvt_neighbours", o.ccvt_neighbours);
        r.rejectUnknown();
    }
    try {
        validate(o);
    } catch (const InputError& e) {
        throw InputError(file + ": " + e.what());
    }
}

}  // namespace caustic::cli
