// Files are written whole or not at all: the bytes and the streaming writer
// leave the destination untouched and no temporary behind when they fail.

#include "caustic/core/io/atomic_file.h"

#include <gtest/gtest.h>

#include <ostream>
#include <stdexcept>

#include "caustic/core/util/error.h"
#include "test_support.h"

namespace caustic {
namespace {

using test::TempDir;

TEST(AtomicFile, WritesWholeFilesAndMakesTheDirectory) {
    TempDir dir;
    writeFileAtomically(dir / "a" / "b.txt", "hello");
    EXPECT_EQ(test::readBytes(dir / "a" / "b.txt"), "hello");
    writeStreamAtomically(dir / "a" / "b.txt", [](std::ostream& os) {
        os << "streamed " << 42;
        return true;
    });
    EXPECT_EQ(test::readBytes(dir / "a" / "b.txt"), "streamed 42");
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir / "a")) names.push_back(e.path().filename().string());
    EXPECT_EQ(names, std::vector<std::string>{"b.txt"});
}

TEST(AtomicFile, AFailedWriterLeavesTheOldFileAndNoTemporary) {
    TempDir dir;
    test::writeBytes(dir / "f.txt", "old");
    EXPECT_THROW(writeStreamAtomically(dir / "f.txt",
                                       [](std::ostream& os) {
                                           os << "half";
                                           return false;
                                       }),
                 InputError);
    EXPECT_THROW(writeStreamAtomically(dir / "f.txt",
                                       [](std::ostream& os) -> bool {
                                           os << "half";
                                           throw std::runtime_error("writer failed");
                                       }),
                 std::runtime_error);
    EXPECT_EQ(test::readBytes(dir / "f.txt"), "old");
    EXPECT_EQ(dir.files(), std::vector<std::string>{"f.txt"});
    test::writeBytes(dir / "file", "x");
    EXPECT_THROW(writeFileAtomically(dir / "file" / "g.txt", "x"), InputError);
}

}  // namespace
}  // namespace caustic
