// The one strict TOML reader behind job, material, machine, tool and stock files.
#include <gtest/gtest.h>

#include <fstream>

#include "caustic/core/io/user_files.h"
#include "caustic/core/util/error.h"
#include "caustic/pipeline/config/material_config.h"
#include "caustic/pipeline/config/toml_reader.h"
#include "test_support.h"

using namespace caustic;

namespace {

using test::inputErrorOf;

}  // namespace

TEST(TomlReader, ReadsEachTypeAndRefusesTheWrongOne) {
    const toml::table t = toml::parse("d = 2.5\ni = 7\nn = -1\nb = true\ns = \"x\"\nw = 3\nbig = 300\nnan = nan\n");
    pipeline::TableReader r(&t, "f.toml", "t");
    double d = 0.0, w = 0.0;
    int i = 0;
    unsigned u = 5;
    std::uint8_t small = 0;
    bool b = false;
    std::string s;
    EXPECT_TRUE(r.read("d", d));
    EXPECT_TRUE(r.read("i", i));
    EXPECT_TRUE(r.read("b", b));
    EXPECT_TRUE(r.read("s", s));
    EXPECT_TRUE(r.read("w", w));  // an integer where a number is asked is a number
    EXPECT_FALSE(r.read("absent", d));
    EXPECT_EQ(d, 2.5);
    EXPECT_EQ(i, 7);
    EXPECT_TRUE(b);
    EXPECT_EQ(s, "x");
    EXPECT_EQ(w, 3.0);
    EXPECT_EQ(inputErrorOf([&] { r.read("n", u); }), "f.toml: t.n is out of range: -1");
    EXPECT_EQ(u, 5u);
    EXPECT_EQ(inputErrorOf([&] { r.read("big", small); }), "f.toml: t.big is out of range: 300");
    EXPECT_EQ(inputErrorOf([&] { r.read("nan", d); }), "f.toml: t.nan must be finite");
    EXPECT_EQ(inputErrorOf([&] { r.read("d", i); }), "f.toml: t.d must be an integer");
    EXPECT_EQ(inputErrorOf([&] { r.read("s", d); }), "f.toml: t.s must be a number");
    EXPECT_EQ(inputErrorOf([&] { r.read("i", b); }), "f.toml: t.i must be true or false");
    EXPECT_EQ(inputErrorOf([&] { r.read("b", s); }), "f.toml: t.b must be a string");
    EXPECT_EQ(inputErrorOf([&] { r.rejectUnknown(); }), "");  // every key was asked for
    const toml::table extra = toml::parse("known = 1\ntypo = 2\n");
    pipeline::TableReader e(&extra, "f.toml", "t");
    int known = 0;
    e.read("known", known);
    EXPECT_EQ(inputErrorOf([&] { e.rejectUnknown(); }), "f.toml: unknown key t.typo");
    pipeline::TableReader none(nullptr, "f.toml", "t");  // a table the file does not have
    EXPECT_FALSE(none.read("known", known));
    EXPECT_EQ(inputErrorOf([&] { none.rejectUnknown(); }), "");
}

TEST(TomlReader, FilesAndTables) {
    test::TempDir dir;
    EXPECT_EQ(inputErrorOf([&] { pipeline::parseTomlFile(dir / "missing.toml"); }),
              (dir / "missing.toml").string() + ": no such file");
    std::ofstream(dir / "bad.toml") << "[material]\nior = = 1\n";
    EXPECT_EQ(
        inputErrorOf([&] { pipeline::parseTomlFile(dir / "bad.toml"); }).rfind((dir / "bad.toml").string() + ":2:", 0),
        0u);
    const toml::table root = toml::parse("[a]\nx = 1\n[b]\ny = 2\n");
    EXPECT_EQ(inputErrorOf([&] { pipeline::checkTables(root, "f.toml", {"a", "b"}); }), "");
    EXPECT_EQ(inputErrorOf([&] { pipeline::checkTables(root, "f.toml", {"a"}); }), "f.toml: unknown table [b]");
    EXPECT_EQ(inputErrorOf([&] { pipeline::checkTables(toml::parse("a = 1\n"), "f.toml", {"a"}); }),
              "f.toml: a must be a table");
    // Through a loader: a material's index may not be infinite, and may not be missing.
    std::ofstream(dir / "inf.toml") << "[material]\nior = inf\n";
    EXPECT_EQ(inputErrorOf([&] { pipeline::readMaterial(dir / "inf.toml"); }),
              (dir / "inf.toml").string() + ": material.ior must be finite");
    std::ofstream(dir / "none.toml") << "[material]\nname = \"glass\"\n";
    EXPECT_EQ(inputErrorOf([&] { pipeline::readMaterial(dir / "none.toml"); }),
              (dir / "none.toml").string() + ": material.ior is missing");
}

TEST(TomlReader, NestingIsBoundedBeforeParsing) {
    // What the parser would build: root keys 1 deep, a [table]'s 2, an
    // [[array]]'s 3, dotted keys and inline values deeper; quoted keys, strings
    // and comments count nothing.
    EXPECT_EQ(pipeline::tomlNestingDepth("a = 1\n"), 1);
    EXPECT_EQ(pipeline::tomlNestingDepth("[t]\nx = 1.5\n"), 2);
    EXPECT_EQ(pipeline::tomlNestingDepth("[a.b]\nc.d = [[1.0, 2.0], [3.0]]\n"), 6);
    EXPECT_EQ(pipeline::tomlNestingDepth("x = {a.b = {c = 1}, d = 2}\n"), 4);
    EXPECT_EQ(pipeline::tomlNestingDepth("[[runs]]\n\"a.b.c\" = 'x.y[{'\ns = \"\"\"[[[.\n.]]\"\"\" # [a.b.c.d]\n"), 3);
    EXPECT_EQ(pipeline::tomlNestingDepth("v = [\n  1.0,\n  2.0,\n]\nw = 3\n"), 2);

    test::TempDir dir;
    std::string header = "[a";
    for (int k = 0; k < 100000; ++k) header += ".a";  // overflowed toml++'s stack
    test::writeBytes(dir / "deep.toml", header + "]\nx = 1\n");
    std::string dotted = "a";
    for (int k = 0; k < 40; ++k) dotted += ".a";
    test::writeBytes(dir / "dotted.toml", dotted + " = 1\n");
    for (const char* name : {"deep.toml", "dotted.toml"}) {
        const std::string e = inputErrorOf([&] { pipeline::parseTomlFile(dir / name); });
        EXPECT_NE(e.find(std::string(name) + ": tables nested"), std::string::npos) << e;
        EXPECT_NE(e.find("more than the 32 allowed"), std::string::npos) << e;
    }
    // The shipped files are far inside the bound.
    for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(CAUSTIC_SOURCE_DIR) + "/configs"))
        if (e.path().extension() == ".toml") {
            EXPECT_LE(pipeline::tomlNestingDepth(test::readBytes(e.path())), 3) << e.path();
            EXPECT_NO_THROW(pipeline::parseTomlFile(e.path())) << e.path();
        }
}

TEST(TomlReader, OnlyRegularFilesOfBoundedSize) {
    test::TempDir dir;
    std::filesystem::create_directory(dir / "job.toml");
    EXPECT_NE(inputErrorOf([&] { pipeline::parseTomlFile(dir / "job.toml"); }).find("job.toml: is a directory"),
              std::string::npos);
    test::writeBytes(dir / "big.toml", "# " + std::string(kMaxConfigBytes, 'x') + "\n");
    EXPECT_NE(inputErrorOf([&] { pipeline::parseTomlFile(dir / "big.toml"); }).find("more than the"),
              std::string::npos);
    EXPECT_NE(inputErrorOf([&] { pipeline::parseTomlFile(dir / "none.toml"); }).find("none.toml: no such file"),
              std::string::npos);
}
