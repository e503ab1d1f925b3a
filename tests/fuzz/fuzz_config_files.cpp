// libFuzzer target for the TOML files: job, material, machine, tool and stock.
// The bytes go into an in-memory file (memfd) that every reader is given by
// path, as a user's file would be. Whatever the bytes:
//  - each reader returns or throws InputError; nothing else escapes and nothing
//    crashes (toml++'s recursion is bounded by the nesting check before parsing);
//  - tomlNestingDepth, which that check uses, is never below the depth of the
//    tree toml++ builds from the same bytes.
// Built by tests/fuzz/CMakeLists.txt (fuzz_config_readers); seeds in seeds/config_files/,
// dictionary config_files.dict.

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/job_config.h"
#include "caustic/pipeline/config/machine_config.h"
#include "caustic/pipeline/config/material_config.h"
#include "caustic/pipeline/config/toml_reader.h"

namespace {

void require(bool ok) {
    if (!ok) std::abort();
}

// The depth of a parsed tree as tomlNestingDepth counts it: root keys at 1.
int depthOf(const toml::node& node, int level) {
    int deepest = level;
    if (const toml::table* t = node.as_table())
        for (const auto& [key, child] : *t) deepest = std::max(deepest, depthOf(child, level + 1));
    if (const toml::array* a = node.as_array())
        for (const toml::node& child : *a) deepest = std::max(deepest, depthOf(child, level + 1));
    return deepest;
}

// Only InputError may come out; anything else escapes to libFuzzer as a crash.
template <class F>
void expectOnlyInputErrors(F&& read) {
    try {
        read();
    } catch (const caustic::InputError& e) {
        require(*e.what() != '\0');
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace caustic;
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);

    // The bound holds for whatever toml++ accepts (within its own nesting limit).
    if (pipeline::tomlNestingDepth(bytes) <= pipeline::kMaxTomlDepth) {
        try {
            const toml::table root = toml::parse(bytes, std::string_view("fuzz.toml"));
            require(depthOf(root, 0) <= pipeline::tomlNestingDepth(bytes));
        } catch (const toml::parse_error&) {}
    }

    static const int fd = ::memfd_create("caustic-fuzz.toml", 0);
    require(fd >= 0);
    require(::ftruncate(fd, 0) == 0);
    require(::pwrite(fd, data, size, 0) == static_cast<ssize_t>(size));
    const std::string path = "/proc/self/fd/" + std::to_string(fd);

    expectOnlyInputErrors([&] {
        pipeline::DesignJob job;
        pipeline::readJobFile(path, job);
    });
    expectOnlyInputErrors([&] { pipeline::readMaterial(path); });
    expectOnlyInputErrors([&] { pipeline::readMachine(path); });
    expectOnlyInputErrors([&] { pipeline::readTool(path); });
    expectOnlyInputErrors([&] { pipeline::readStock(path, planner::Machine{}); });
    return 0;
}
