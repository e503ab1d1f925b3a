// The paths a user gives: inputs are regular files of bounded size, read
// without blocking on a FIFO; an output that is a device, a FIFO, a socket or a
// directory is never replaced; no output is one of the inputs, by identity.

#include "caustic/core/io/user_files.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "caustic/core/io/atomic_file.h"
#include "caustic/core/io/image_io.h"
#include "caustic/core/io/json_file.h"
#include "caustic/core/io/pfm.h"
#include "caustic/core/util/error.h"
#include "test_support.h"

namespace caustic {
namespace {

namespace fs = std::filesystem;
using test::inputErrorOf;
using test::TempDir;

// A bound Unix socket at `path`; the descriptor is left open for the test's life.
void makeSocket(const fs::path& path) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    ASSERT_LT(path.string().size(), sizeof a.sun_path);
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path.c_str());
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
}

mode_t modeOf(const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
    return st.st_mode;
}

TEST(UserFiles, InputsAreRegularFilesReadWithoutBlockingAndBounded) {
    TempDir dir;
    ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);  // no writer: a blocking open would hang here
    makeSocket(dir / "sock");
    fs::create_directory(dir / "sub");
    test::writeBytes(dir / "ten", "0123456789");

    EXPECT_NE(inputErrorOf([&] { readInputFile(dir / "fifo", "an image", 100); }).find("fifo: is a FIFO, not an image"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readInputFile(dir / "sock", "a job file", 100); }).find("is a socket"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readInputFile(dir / "sub", "a program", 100); }).find("is a directory"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readInputFile("/dev/zero", "a program", 100); }).find("is a character device"),
              std::string::npos);  // would read without end
    EXPECT_NE(inputErrorOf([&] { readInputFile(dir / "none", "a program", 100); }).find("no such file"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readInputFile(dir / "ten", "a program", 9); }).find("10 bytes, more than the 9"),
              std::string::npos);
    EXPECT_EQ(readInputFile(dir / "ten", "a program", 10), "0123456789");
    // A file whose size stat does not tell (/proc) is still bounded.
    EXPECT_NE(inputErrorOf([&] { readInputFile("/proc/self/maps", "a program", 16); }).find("more than the 16"),
              std::string::npos);
    EXPECT_NO_THROW(requireRegularInput(dir / "ten", "a program"));
    EXPECT_THROW(requireRegularInput(dir / "fifo", "a program"), InputError);

    // The readers of every kind of file go through it.
    EXPECT_NE(inputErrorOf([&] { loadLuminance(dir / "fifo"); }).find("FIFO"), std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readPfm(dir / "sub"); }).find("directory"), std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readJsonObjectFile(dir / "fifo", "a sidecar"); }).find("FIFO"), std::string::npos);
}

TEST(UserFiles, JsonFilesAreObjects) {
    TempDir dir;
    test::writeBytes(dir / "array.json", "[1, 2]");
    test::writeBytes(dir / "bad.json", "{\"a\": ");
    test::writeBytes(dir / "ok.json", "{\"a\": 1}");
    EXPECT_NE(inputErrorOf([&] { readJsonObjectFile(dir / "array.json", "a sidecar"); }).find("holds a JSON array"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { readJsonObjectFile(dir / "bad.json", "a sidecar"); }).find("not valid JSON"),
              std::string::npos);
    EXPECT_EQ(readJsonObjectFile(dir / "ok.json", "a sidecar").at("a"), 1);
}

TEST(UserFiles, OutputsThatAreNotRegularFilesAreNeverReplaced) {
    TempDir dir;
    ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
    makeSocket(dir / "sock");
    fs::create_directory(dir / "sub");
    fs::create_symlink(dir / "fifo", dir / "to-fifo");
    fs::create_symlink(dir / "nothing", dir / "dangling");
    for (const char* name : {"fifo", "sock", "sub", "to-fifo", "dangling"}) {
        const mode_t before = modeOf(dir / name);
        EXPECT_NE(inputErrorOf([&] { writeFileAtomically(dir / name, "x"); }), "") << name;
        EXPECT_EQ(modeOf(dir / name), before) << name;
    }
    EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"dangling", "fifo", "sock", "sub", "to-fifo"}));  // no temporaries

    // /dev/null is only looked at: the check refuses it before anything is opened.
    struct stat before {
    }, after{};
    ASSERT_EQ(::stat("/dev/null", &before), 0);
    EXPECT_NE(inputErrorOf([] { requireReplaceableOutput("/dev/null"); }).find("is a character device"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([] { checkOutputs({"/dev/null"}, {}); }), "");
    ASSERT_EQ(::stat("/dev/null", &after), 0);
    EXPECT_TRUE(S_ISCHR(after.st_mode));
    EXPECT_EQ(after.st_rdev, before.st_rdev);

    // A symlink to a regular file stays a symlink; the file it names is replaced.
    test::writeBytes(dir / "real.txt", "old");
    fs::create_symlink("real.txt", dir / "link.txt");
    writeFileAtomically(dir / "link.txt", "new");
    EXPECT_TRUE(fs::is_symlink(dir / "link.txt"));
    EXPECT_EQ(test::readBytes(dir / "real.txt"), "new");
}

TEST(UserFiles, NoOutputIsAnInputWhateverItsName) {
    TempDir dir;
    test::writeBytes(dir / "in.png", "picture");
    fs::create_hard_link(dir / "in.png", dir / "hard.png");
    fs::create_symlink(dir / "in.png", dir / "soft.png");
    fs::create_directory(dir / "sub");
    const fs::path in = dir / "in.png";
    for (const fs::path& out : {in, dir / "hard.png", dir / "soft.png", dir / "sub" / ".." / "in.png"}) {
        const std::string e = inputErrorOf([&] { checkOutputs({dir / "other.json", out}, {dir / "job.toml", in}); });
        EXPECT_NE(e.find(out.string()), std::string::npos) << e;
        EXPECT_NE(e.find(out == in ? "is also an input" : "is the same file as the input"), std::string::npos) << e;
    }
    EXPECT_NE(inputErrorOf([&] {
                  checkOutputs({dir / "a.json", dir / "sub" / ".." / "a.json"}, {in});
              }).find("two of the outputs"),
              std::string::npos);
    EXPECT_NO_THROW(checkOutputs({dir / "out.png", dir / "sub" / "in.png"}, {in, dir / "missing.toml"}));
    EXPECT_EQ(test::readBytes(in), "picture");
    EXPECT_EQ(fileIdentity(dir / "hard.png"), fileIdentity(in));
    EXPECT_FALSE(fileIdentity(dir / "missing"));
}

}  // namespace
}  // namespace caustic
