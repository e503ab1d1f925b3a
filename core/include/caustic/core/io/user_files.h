#pragma once
// What a path the user gives may be. An input is a regular file of bounded
// size (a FIFO would block the read, a device would read without end, a
// directory is a mistake); an output that exists is a regular file (a device
// or a FIFO is never replaced by one), and no output is one of the command's
// inputs, whatever its name. Every refusal is one InputError naming the path.

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace caustic {

// Size limits of the inputs, checked from the file's size before it is read.
inline constexpr std::uint64_t kMaxConfigBytes = 1ull << 20;     // TOML job, material, machine, tool, stock files
inline constexpr std::uint64_t kMaxJsonBytes = 256ull << 20;     // sidecars, plan.json, mixtures
inline constexpr std::uint64_t kMaxProgramBytes = 2ull << 30;    // RML-1 and G-code programs, toolpaths
inline constexpr std::uint64_t kMaxImageBytes = 2ull << 30;      // PNG, JPEG and PFM pictures and surfaces
inline constexpr std::uint64_t kMaxJournalBytes = 256ull << 20;  // send's journals

// The whole of a regular file. `what` names the kind of file in messages ("an
// image", "a job file"). Throws InputError for a missing or unreadable path, a
// directory, a FIFO, a device or a socket (refused without blocking on it), or a
// file of more than max_bytes.
std::string readInputFile(const std::filesystem::path& path, std::string_view what, std::uint64_t max_bytes);

// The same checks without reading: the path exists and is a regular file.
void requireRegularInput(const std::filesystem::path& path, std::string_view what);

// A file's identity (device and inode, after symlinks): two names of one file
// compare equal. Empty for a path that does not exist.
struct FileIdentity {
    dev_t device = 0;
    ino_t inode = 0;
    bool operator==(const FileIdentity&) const = default;
};
std::optional<FileIdentity> fileIdentity(const std::filesystem::path& path);

// An output may be written: if it exists (after symlinks) it is a regular file,
// and a symlink is not dangling. Throws InputError otherwise.
void requireReplaceableOutput(const std::filesystem::path& path);

// The one check every command makes before it does any work: each output may
// be written (requireReplaceableOutput), is not one of `inputs` (compared by
// identity: another name, a hard link or a symlink of an input is refused) and
// is not another output.
void checkOutputs(const std::vector<std::filesystem::path>& outputs, const std::vector<std::filesystem::path>& inputs);

// "a directory", "a FIFO", "a character device", ... for a stat mode.
std::string fileKindName(mode_t mode);

}  // namespace caustic
