// furrow tests — running the furrow binary (FURROW_BINARY) as a user would, in scratch folders
// under FURROW_TEST_TMP, and the beds they share. Used by the command-line, run-folder and render tests.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

namespace furrow::testing {

namespace fs = std::filesystem;

/// Exit code (128 + signal if killed) and what the program printed.
struct Result {
    int code = -1;
    std::string out, err;
};

/// A fresh scratch folder (removed at the start, so a failed test leaves its files to look at).
inline fs::path scratch(const std::string& prefix, const std::string& name) {
    const fs::path dir = fs::path(FURROW_TEST_TMP) / (prefix + "_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

inline void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

/// The path in single quotes, for a shell command line.
inline std::string quote(const fs::path& path) {
    std::string quoted = path.string();  // (not "'" + ...: GCC 12 warns a false -Wrestrict on it)
    quoted.insert(quoted.begin(), '\'');
    quoted += '\'';
    return quoted;
}

inline std::string readText(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

/// Runs a shell command line, with the furrow binary as $F, stdout and stderr captured in dir.
inline Result shell(const std::string& commandLine, const fs::path& dir) {
    const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
    const std::string command = "F='" + std::string(FURROW_BINARY) + "'; " + commandLine + " > '" + out.string() +
                                "' 2> '" + err.string() + "'";
    const int status = std::system(command.c_str());
    Result result;
    result.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    result.out = readText(out);
    result.err = readText(err);
    return result;
}

/// Runs furrow with these arguments.
inline Result furrow(const std::string& arguments, const fs::path& dir) { return shell("\"$F\" " + arguments, dir); }

/// The bed `furrow prepare` makes of this scene text, prepared once for the test binary and kept as
/// FURROW_TEST_TMP/NAME.state (published by a rename, so tests running at the same time see a whole
/// file or none); returns its path.
inline std::string preparedBed(const std::string& name, const std::string& sceneText) {
    const fs::path bed = fs::path(FURROW_TEST_TMP) / (name + ".state");
    if (fs::exists(bed)) return bed.string();
    const fs::path dir = fs::path(FURROW_TEST_TMP) / (name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    writeText(dir / "scene.toml", sceneText);
    const auto result = furrow("prepare " + quote(dir / "scene.toml") + " -o " + quote(dir / "bed.state") + " -q", dir);
    EXPECT_EQ(result.code, 0) << result.err;
    fs::rename(dir / "bed.state", bed);
    fs::remove_all(dir);
    return bed.string();
}

}  // namespace furrow::testing
