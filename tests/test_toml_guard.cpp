// The guard in front of the packaged toml++ (io/toml_guard.h): the two inputs the scene fuzzer found
// are refused with furrow's own message and line before toml++ sees them (under UBSan the first
// reaches __builtin_unreachable inside toml++, the second fails an assertion in builds without NDEBUG),
// while text outside ASCII inside strings and comments, and arrays that span lines, still parse.
#include <gtest/gtest.h>

#include <string>

#include "scene_file.h"
#include "toml_guard.h"

namespace furrow {
namespace {

std::string refusal(const std::string& text, const std::vector<std::string>& overrides = {}) {
    try {
        parseScene(text, "test.toml", ".", overrides);
    } catch (const SceneFileError& error) {
        return error.what();
    }
    return "";
}

TEST(TomlGuard, NonAsciiKeyIsRefusedWithItsLine) {
    const std::string message = refusal("[plow]\nangle = 45.0\nnam\xcd\x92 = \"x\"\n");
    EXPECT_NE(message.find("test.toml:3:"), std::string::npos) << message;
    EXPECT_NE(message.find("outside ASCII"), std::string::npos) << message;
    // Code points from both ranges where toml++'s whitespace test is unreachable.
    EXPECT_NE(refusal("name\xc2\xa1 = 1\n").find("outside ASCII"), std::string::npos);
    EXPECT_NE(refusal("name = 1 \xe3\x80\x81\n").find("outside ASCII"), std::string::npos);
}

TEST(TomlGuard, BracketClosingTheOtherKindIsRefused) {
    // The fuzzer's input (a --set value; toml++ asserted in parse_value): the guard keeps it from toml++, so the
    // value is read as the text it is, which run.total_time refuses; the same in a file is refused as such.
    EXPECT_NE(refusal("", {"run.total_time=[[[}[[[["}).find("run.total_time"), std::string::npos);
    EXPECT_NE(refusal("[run]\ntotal_time = 5\nx = [1,\n }\n").find("test.toml:4: a '}' closes an array"), std::string::npos);
    EXPECT_NE(refusal("x = {a = [1]]\n").find("a ']' closes an inline table"), std::string::npos);
    // Nested arrays and inline tables that close in order are left to the scene's own checks.
    EXPECT_EQ(refusal("x = [[1, 2], {a = [3]}]\n").find("closes"), std::string::npos);
}

TEST(TomlGuard, QuoteRightAfterAValuesTextIsRefused) {
    // The fuzzer's input: toml++ took `1.'m` for a value and read on into the non-ASCII bytes.
    EXPECT_NE(refusal("[plow]\ntip_depth = 1.'m\xcc\x84, x'\n").find("test.toml:2: a quote right after '.'"),
              std::string::npos);
    EXPECT_NE(refusal("name = fuzz\"x\"\n").find("a quote right after 'z'"), std::string::npos);
    // Dotted keys with quoted parts and strings after '=', '[' or ',' are TOML and pass the guard.
    EXPECT_EQ(refusal("name = \"a\"\ndescription = 'b'\nx = [\"c\",'d']\n").find("a quote right after"),
              std::string::npos);
    EXPECT_EQ(refusal("plow.'angle' = 30\n").find("a quote right after"), std::string::npos);
}

TEST(TomlGuard, TableHeaderWithoutAKeyIsRefused) {
    for (const char* text : {"[=", "[=\n", "[ =]\n", "[[=]]\n", "name = \"x\"\n[\n", "[#]\n"}) {
        const std::string message = refusal(text);
        EXPECT_NE(message.find("a table header starts with"), std::string::npos) << text << ": " << message;
    }
    EXPECT_NE(refusal("name = \"x\"\n\n [=]\n").find("test.toml:3:"), std::string::npos);
}

TEST(TomlGuard, TextOutsideAsciiInStringsAndCommentsStillParses) {
    const std::string text =
        "\xEF\xBB\xBF# un sillon labour\xc3\xa9 \xcd\x92\n"
        "name = \"Sill\xc3\xb3n \xcd\x92 [=\"\n"
        "[plow] # l'\xc3\xa2ge\n"
        "angle = 30.0\n"
        "[bed]\n"
        "file = '''\n[=\xcd\x92'''\n"
        "[fields]\n"
        "x_min = -2.0\n";
    EXPECT_EQ(refusal(text), "");
    const Scene scene = parseScene(text, "test.toml");
    EXPECT_EQ(scene.params.name, "Sill\xc3\xb3n \xcd\x92 [=");
    EXPECT_EQ(scene.params.plow.angleOfAttack, 30.0);
    // A value's array on several lines is not a table header; escapes and closing quotes are followed.
    EXPECT_EQ(refusal("name = \"a\\\"[=\"\n[grains]\ncount = 10\n[[grains.list]]\nx = 1.0\ny = 1.0\n"), "");
    EXPECT_EQ(refusal("name = \"\"\"x\"\"\"\"\n[plow]\nangle = 40.0\n"), "");
    guardTomlText("a = [\n  [1, 2],\n  [\n3]\n]\n[b]\n", "test.toml");  // does not throw
}

TEST(TomlGuard, OverridesAreGuardedToo) {
    // A value that is not TOML is taken as a string (quoted), so text outside ASCII is a name.
    const Scene scene = parseScene("", "test.toml", ".", {"name=Sill\xc3\xb3n"});
    EXPECT_EQ(scene.params.name, "Sill\xc3\xb3n");
    EXPECT_NE(refusal("", {"plow.angle=4\xcd\x92"}).find("plow.angle"), std::string::npos);
}

}  // namespace
}  // namespace furrow
