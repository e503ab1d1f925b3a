#pragma once
// Files are written whole or not at all: to a temporary name beside the
// destination, then renamed over it.

#include <filesystem>
#include <string_view>

namespace caustic {

// Writes `bytes` to `path` atomically; creates the parent directory if missing.
// Throws InputError naming the path if it cannot be written.
void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace caustic
