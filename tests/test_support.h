#pragma once
// Helpers shared by the tests: temporary directories, hand-made PNG bytes,
// running the `caustic` binary.

#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "caustic/core/util/error.h"
#include "caustic/core/util/image.h"

namespace caustic::test {

// A fresh directory under the system temporary directory, removed on scope exit.
class TempDir {
  public:
    TempDir() {
        std::string pattern = (std::filesystem::temp_directory_path() / "caustic-test-XXXXXX").string();
        if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
        path_ = pattern;
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    const std::filesystem::path& path() const { return path_; }
    std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
    // Names of the files inside, sorted.
    std::vector<std::string> files() const {
        std::vector<std::string> out;
        for (const auto& e : std::filesystem::directory_iterator(path_)) out.push_back(e.path().filename().string());
        std::sort(out.begin(), out.end());
        return out;
    }

  private:
    std::filesystem::path path_;
};

// `p` in single quotes for a shell command line. Appended, not "'" + s + "'":
// GCC 12 reports that as an overlapping memcpy at -O3 (a false -Wrestrict, GCC PR 105651).
inline std::string quoted(const std::filesystem::path& p) {
    std::string q = "'";
    q += p.string();
    q += '\'';
    return q;
}

inline void writeBytes(const std::filesystem::path& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string readBytes(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

inline void putU32(std::string& s, std::uint32_t v) {
    for (int k = 3; k >= 0; --k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}

// A PNG chunk with its length and CRC.
inline std::string pngChunk(const std::string& type, const std::string& data) {
    std::string c;
    putU32(c, static_cast<std::uint32_t>(data.size()));
    const std::string body = type + data;
    c += body;
    putU32(c, static_cast<std::uint32_t>(::crc32(0, reinterpret_cast<const Bytef*>(body.data()), body.size())));
    return c;
}

// A PNG signature and IHDR only (for headers that claim impossible sizes).
inline std::string pngHeaderOnly(std::uint32_t width, std::uint32_t height, int bit_depth = 8, int color_type = 0) {
    std::string png("\x89PNG\r\n\x1a\n", 8);
    std::string ihdr;
    putU32(ihdr, width);
    putU32(ihdr, height);
    ihdr.push_back(static_cast<char>(bit_depth));
    ihdr.push_back(static_cast<char>(color_type));
    ihdr.append(3, '\0');  // compression, filter, interlace
    png += pngChunk("IHDR", ihdr);
    return png;
}

// A complete PNG from raw samples: `rows` holds height rows of width * channels
// samples of bit_depth bits (8 or 16, big-endian), without filter bytes.
inline std::string makePng(std::uint32_t width, std::uint32_t height, int bit_depth, int color_type,
                           const std::string& rows, const std::string& extra_chunks = "") {
    std::string png = pngHeaderOnly(width, height, bit_depth, color_type);
    png += extra_chunks;
    const std::size_t row_bytes = height ? rows.size() / height : 0;
    std::string raw;
    for (std::uint32_t y = 0; y < height; ++y) {
        raw.push_back('\0');  // filter type none
        raw += rows.substr(y * row_bytes, row_bytes);
    }
    uLongf size = ::compressBound(raw.size());
    std::string z(size, '\0');
    ::compress(reinterpret_cast<Bytef*>(z.data()), &size, reinterpret_cast<const Bytef*>(raw.data()), raw.size());
    z.resize(size);
    png += pngChunk("IDAT", z);
    png += pngChunk("IEND", "");
    return png;
}

struct RunResult {
    int exit_code = -1;
    std::string err;  // stderr
};

// Runs the caustic binary with `args` (already shell-quoted as needed).
inline RunResult runCaustic(const std::string& args, const std::filesystem::path& scratch) {
    const std::filesystem::path err = scratch / "stderr.txt";
    const std::string cmd = std::string(CAUSTIC_BINARY) + " " + args + " > /dev/null 2> '" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.err = readBytes(err);
    std::filesystem::remove(err);
    return r;
}

// The image mirrored left to right (columns) or top to bottom: the wrong
// answers an orientation test compares against.
inline Image mirroredImage(const Image& a, bool columns) {
    Image out = a;
    for (int r = 0; r < a.height; ++r)
        for (int c = 0; c < a.width; ++c) out.at(c, r) = columns ? a.at(a.width - 1 - c, r) : a.at(c, a.height - 1 - r);
    return out;
}

inline int countLines(const std::string& s) {
    int n = 0;
    for (char c : s) n += c == '\n';
    if (!s.empty() && s.back() != '\n') ++n;
    return n;
}

// The message of the InputError that f throws; empty if it throws none.
inline std::string inputErrorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

}  // namespace caustic::test
