// What a run folder guarantees (README "Reliability"), tested on the furrow binary: a SIGKILL at any
// write, rename or unlink of a checkpoint (strace fault injection) leaves a folder that resumes to the
// uninterrupted run bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "process_support.h"

namespace {

namespace fs = std::filesystem;
using furrow::testing::furrow;
using furrow::testing::readText;
using furrow::testing::Result;
using furrow::testing::shell;

fs::path scratch(const std::string& name) { return furrow::testing::scratch("folder", name); }

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string quote(const fs::path& path) {
    std::string quoted = path.string();  // (not "'" + ...: GCC 12 warns a false -Wrestrict on it)
    quoted.insert(quoted.begin(), '\'');
    quoted += '\'';
    return quoted;
}

/// A small plow run (100 grains, L = 12 d, one thread) with coarse-grained fields from t = 0, a
/// checkpoint every 500 steps and a snapshot every 1000; `extra` is appended (more sections).
std::string smallScene(double totalTime, const std::string& bed, const std::string& extra = "") {
    std::ostringstream text;
    text << "name = \"small\"\n[grains]\ncount = 100\n[domain]\nlength = 12.0\n"
         << "[numerics]\nthreads = 1\nmax_overlap_fraction = 1.0\n"
         << "[preparation]\nsettled_kinetic_energy = 1e-2\nmax_settle_time = 60.0\n"
         << "[plow]\nlength = 3.0\ntip_depth = 1.0\nlowering_speed = 1.0\nstart_clearance = 0.5\n"
         << "[run]\ntotal_time = " << totalTime << "\nsample_interval = 10\ncheckpoint_interval = 500\nsnapshot_interval = 1000\n"
         << "[fields]\nx_min = -3.0\nx_max = 6.0\ny_min = -3.0\ny_max = 3.0\nwidth = 0.5\nsample_interval = 50\nstart = 0.0\n"
         << extra;
    if (!bed.empty()) text << "[bed]\nfile = \"" << bed << "\"\n";
    return text.str();
}

/// The small scene's bed, prepared once for the tests of this file (atomically published).
std::string smallBed() {
    const fs::path bed = fs::path(FURROW_TEST_TMP) / "folder_small_bed.state";
    if (fs::exists(bed)) return bed.string();
    const fs::path dir = fs::path(FURROW_TEST_TMP) / ("folder_bed_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    writeText(dir / "s.toml", smallScene(1, ""));
    const auto result = furrow("prepare " + quote(dir / "s.toml") + " -o " + quote(dir / "bed.state") + " -q", dir);
    EXPECT_EQ(result.code, 0) << result.err;
    fs::rename(dir / "bed.state", bed);
    fs::remove_all(dir);
    return bed.string();
}

std::string jsonString(const std::string& json, const std::string& key) {
    std::smatch match;
    if (std::regex_search(json, match, std::regex("\"" + key + "\": \"([^\"]*)\""))) return match[1];
    return "";
}

bool haveStrace() { return std::system("strace -V > /dev/null 2>&1") == 0; }

/// One traced system call of the run's main thread: its name, its number among the main thread's calls
/// of that name (strace counts injections per system call and per thread), and the file it touched.
struct Call {
    std::string name;
    int ordinal = 0;
    std::string path;
    std::string line;
};

const char* kTraced = "execve,write,writev,rename,renameat,renameat2,unlink,unlinkat";

/// The main thread's file-changing calls in an strace -f -y log.
std::vector<Call> mainThreadCalls(const std::string& log) {
    std::vector<Call> calls;
    std::map<std::string, int> counts;
    std::istringstream in(log);
    std::string line, mainPid;
    const std::regex pattern(R"(^(\d+) +([a-z0-9_]+)\((.*))");
    while (std::getline(in, line)) {
        std::smatch match;
        if (!std::regex_search(line, match, pattern)) continue;
        if (mainPid.empty()) mainPid = match[1];  // the first line is the execve of the main thread
        if (match[1] != mainPid || match[2] == "execve") continue;
        Call call{match[2], ++counts[match[2]], "", line};
        const std::string args = match[3];
        std::smatch path;
        if (std::regex_search(args, path, std::regex(R"(^\d+<([^>]*)>)"))) call.path = path[1];  // write(fd<path>, ...)
        else if (std::regex_search(args, path, std::regex(R"(^(?:AT_FDCWD, )?"[^"]*", (?:AT_FDCWD, )?"([^"]*)\")")))
            call.path = path[1];  // rename(from, to): the name it makes
        else if (std::regex_search(args, path, std::regex(R"(^(?:AT_FDCWD, )?"([^"]*)\")"))) call.path = path[1];  // unlink
        calls.push_back(call);
    }
    return calls;
}

/// Whether a call belongs to a checkpoint (not a snapshot, an end-of-run output or a message).
bool checkpointCall(const Call& call) {
    if (call.path.empty() || call.path.find("/snapshots/") != std::string::npos || call.path.find("snapshots/") == 0) return false;
    const std::string file = fs::path(call.path).filename().string();
    for (const char* end : {"fields.csv", "fields.vti", "spectra.csv", "summary.json"})
        if (file.rfind(end, 0) == 0) return false;
    return call.path.find("pipe:") == std::string::npos && call.path.find("/dev/") != 0;
}

// Issue 15 item 1: SIGKILL at every write, rename and unlink of every checkpoint after the first one
// (the first one has no older checkpoint to fall back on) and --resume still ends bit-identical to
// the uninterrupted run: the state hash, the time series and the spectra.
TEST(RunFolder, KillAtEveryCheckpointSystemCallResumesBitIdentically) {
    if (!haveStrace()) GTEST_SKIP() << "strace is not installed (scripts/install-deps.sh installs it)";
    const auto dir = scratch("kill");
    writeText(dir / "s.toml", smallScene(0.35, smallBed()));
    const std::string scene = quote(dir / "s.toml");
    const auto straight = furrow("run " + scene + " -o " + quote(dir / "straight") + " -q", dir);
    ASSERT_EQ(straight.code, 0) << straight.err;
    const std::string straightSummary = readText(dir / "straight" / "summary.json");
    const std::string straightSeries = readText(dir / "straight" / "timeseries.csv");
    ASSERT_FALSE(jsonString(straightSummary, "state_hash").empty());

    // The run's calls, once, to learn where each checkpoint's writes and renames fall.
    const auto traced = shell("strace -f -qq -y -o " + quote(dir / "trace.log") + " -e trace=" + kTraced + " \"$F\" run " +
                                  scene + " -o " + quote(dir / "traced") + " -q",
                              dir);
    ASSERT_EQ(traced.code, 0) << traced.err;
    const auto calls = mainThreadCalls(readText(dir / "trace.log"));
    // A checkpoint starts by appending the rows sampled since the last one to timeseries.csv.
    std::vector<size_t> appends;
    for (size_t k = 0; k < calls.size(); ++k)
        if ((calls[k].name == "write" || calls[k].name == "writev") && fs::path(calls[k].path).filename() == "timeseries.csv" &&
            (k == 0 || fs::path(calls[k - 1].path).filename() != "timeseries.csv"))
            appends.push_back(k);
    ASSERT_GE(appends.size(), 4u) << "expected a checkpoint at steps 0, 500, 1000, 1500 and the end";
    std::vector<Call> points;
    for (size_t k = appends[1]; k < calls.size(); ++k)
        if (checkpointCall(calls[k])) points.push_back(calls[k]);
    ASSERT_GE(points.size(), 4u * 4u);  // at least a write and a rename of the state and of the fields, per checkpoint

    int killed = 0;
    for (const Call& point : points) {
        SCOPED_TRACE(point.line.substr(0, 160));
        const std::string name = point.name + "_" + std::to_string(point.ordinal);
        const fs::path out = dir / ("k_" + name);
        const auto run = shell("strace -f -qq -o /dev/null -e trace=" + point.name + " -e inject=" + point.name +
                                   ":signal=KILL:when=" + std::to_string(point.ordinal) + " \"$F\" run " + scene + " -o " +
                                   quote(out) + " -q",
                               dir);
        ASSERT_EQ(run.code, 128 + 9) << "the run was not killed at " << name << ": " << run.err;
        ++killed;
        ASSERT_FALSE(fs::exists(out / "summary.json"));
        const auto resumed = furrow("run --resume " + quote(out) + " -q", dir);
        ASSERT_EQ(resumed.code, 0) << "killed at " << name << ": " << resumed.err;
        EXPECT_EQ(jsonString(readText(out / "summary.json"), "state_hash"), jsonString(straightSummary, "state_hash")) << name;
        EXPECT_TRUE(readText(out / "timeseries.csv") == straightSeries) << name;
        EXPECT_TRUE(readText(out / "spectra.csv") == readText(dir / "straight" / "spectra.csv")) << name;
        if (!HasFailure()) fs::remove_all(out);
    }
    EXPECT_EQ(killed, static_cast<int>(points.size()));
}

}  // namespace
