#pragma once
// Files are written whole or not at all: to a temporary name beside the
// destination, then renamed over it.

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string_view>

namespace caustic {

// Writes `bytes` to `path` atomically; creates the parent directory if missing.
// Throws InputError naming the path if it cannot be written.
void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes);

// The same for a writer that streams (a library's writer, a large file):
// `write` fills a binary stream on the temporary file and returns whether it
// succeeded. If it returns false, throws, or the stream fails, the temporary
// is removed, the destination is left as it was, and InputError names the path
// (an exception from `write` propagates unchanged).
void writeStreamAtomically(const std::filesystem::path& path, const std::function<bool(std::ostream&)>& write);

}  // namespace caustic
