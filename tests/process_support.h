// furrow tests — running the furrow binary (FURROW_BINARY) as a user would, in scratch folders
// under FURROW_TEST_TMP. Shared by the command-line and render tests.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>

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

}  // namespace furrow::testing
