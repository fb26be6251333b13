// What a run folder guarantees (README "Reliability"), tested on the furrow binary: a SIGKILL at any
// write, rename or unlink of a checkpoint (strace fault injection) leaves a folder that resumes to the
// uninterrupted run bit for bit; a resume refuses a folder it cannot continue and changes nothing; one
// process at a time; --force and snapshots/; missing parent folders; the final snapshot.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <csignal>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "process_support.h"

namespace {

namespace fs = std::filesystem;
using furrow::testing::furrow;
using furrow::testing::quote;
using furrow::testing::readText;
using furrow::testing::Result;
using furrow::testing::shell;
using furrow::testing::writeText;

fs::path scratch(const std::string& name) { return furrow::testing::scratch("folder", name); }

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
std::string smallBed() { return furrow::testing::preparedBed("folder_small_bed", smallScene(1, "")); }

std::string jsonString(const std::string& json, const std::string& key) {
    std::smatch match;
    if (std::regex_search(json, match, std::regex("\"" + key + "\": \"([^\"]*)\""))) return match[1];
    return "";
}

bool haveStrace() { return std::system("strace -V > /dev/null 2>&1") == 0; }

/// LeakSanitizer cannot run under ptrace (the asan preset's furrow would die at exit under strace): the
/// traced runs go without it; the rest of ASan and UBSan stay on (no effect in other builds).
constexpr const char* kUntracedLeaks = "ASAN_OPTIONS=detect_leaks=0 ";

/// One traced system call of the run's main thread: its name, its number among the main thread's calls
/// of that name (strace counts injections per system call and per thread), and the file it touched.
struct Call {
    std::string name;
    int ordinal = 0;
    std::string path;
    int fd = -1;  ///< write, writev: the file descriptor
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
        Call call{match[2], ++counts[match[2]], "", -1, line};
        const std::string args = match[3];
        std::smatch path;
        if (std::regex_search(args, path, std::regex(R"(^(\d+)<([^>]*)>)"))) {  // write(fd<path>, ...)
            call.fd = std::stoi(path[1]);
            call.path = path[2];
        }
        else if (std::regex_search(args, path, std::regex(R"(^(?:AT_FDCWD, )?"[^"]*", (?:AT_FDCWD, )?"([^"]*)\")")))
            call.path = path[1];  // rename(from, to): the name it makes
        else if (std::regex_search(args, path, std::regex(R"(^(?:AT_FDCWD, )?"([^"]*)\")"))) call.path = path[1];  // unlink
        calls.push_back(call);
    }
    return calls;
}

/// Whether a call belongs to a checkpoint (not a snapshot, an end-of-run output or a message).
bool checkpointCall(const Call& call) {
    if (call.fd == 1 || call.fd == 2) return false;
    if (call.path.empty() || call.path.find("/snapshots/") != std::string::npos || call.path.find("snapshots/") == 0) return false;
    const std::string file = fs::path(call.path).filename().string();
    for (const char* end : {"fields.csv", "fields.vti", "spectra.csv", "summary.json"})
        if (file.rfind(end, 0) == 0) return false;
    return call.path.find("pipe:") == std::string::npos && call.path.find("/dev/") != 0;
}

// Issue 15 item 1: SIGKILL at every write, rename and unlink of a checkpoint (the second one, and the
// last one; the first has no older checkpoint to fall back on) and --resume still ends bit-identical
// to the uninterrupted run: the state hash, the time series and the spectra.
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
    const auto traced = shell(std::string(kUntracedLeaks) + "strace -f -qq -y -o " + quote(dir / "trace.log") + " -e trace=" + kTraced + " \"$F\" run " +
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
    // Every call of the second checkpoint (step 500) and of the last one (the end of the run, then the
    // end-of-run outputs follow): the checkpoints between run the same code.
    std::vector<Call> points;
    for (size_t k = appends[1]; k < calls.size(); ++k)
        if ((k < appends[2] || k >= appends.back()) && checkpointCall(calls[k])) points.push_back(calls[k]);
    ASSERT_GE(points.size(), 2u * 4u);  // at least a write and a rename of the state and of the fields, per checkpoint

    int killed = 0;
    for (const Call& point : points) {
        SCOPED_TRACE(point.line.substr(0, 160));
        const std::string name = point.name + "_" + std::to_string(point.ordinal);
        const fs::path out = dir / ("k_" + name);
        const auto run = shell(std::string(kUntracedLeaks) + "strace -f -qq -o /dev/null -e trace=" + point.name + " -e inject=" + point.name +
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

/// Every file of a folder (but run.lock) and its bytes.
std::map<std::string, std::string> folderBytes(const fs::path& dir) {
    std::map<std::string, std::string> files;
    for (const auto& entry : fs::recursive_directory_iterator(dir))
        if (entry.is_regular_file() && entry.path().filename() != "run.lock")
            files[fs::relative(entry.path(), dir).string()] = readText(entry.path());
    return files;
}

/// The folder's one file whose name starts with stem (checkpoint_ or fields_).
fs::path generationFile(const fs::path& dir, const std::string& stem) {
    for (const auto& entry : fs::directory_iterator(dir))
        if (entry.path().filename().string().rfind(stem, 0) == 0) return entry.path();
    return {};
}

int countLines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

// Issue 15 item 3: --resume checks what it continues against the run's scene and the checkpoint's
// hashes, and refuses (one line, non-zero exit) before it changes anything in the folder.
TEST(RunFolder, ResumeRefusesWhatItCannotContinueAndChangesNothing) {
    const auto dir = scratch("refuse");
    writeText(dir / "s.toml", smallScene(0.35, smallBed()));
    const std::string scene = quote(dir / "s.toml");
    // A run stopped at step 1200 (its last checkpoint at 1000), and the same of another scene.
    ASSERT_EQ(furrow("run " + scene + " -o " + quote(dir / "base") + " -q --crash-at-step 1200", dir).code, 99);
    ASSERT_EQ(furrow("run " + scene + " -o " + quote(dir / "other") + " -q --crash-at-step 1200 --set plow.angle=30", dir).code, 99);
    struct Case {
        std::string name;
        std::function<void(const fs::path&)> damage;
        const char* expected;
    };
    const std::vector<Case> cases = {
        {"another_scenes_checkpoint",
         [&](const fs::path& out) {
             fs::remove(generationFile(out, "checkpoint_"));
             fs::remove(generationFile(out, "fields_"));
             for (const char* stem : {"checkpoint_", "fields_"}) {
                 const fs::path from = generationFile(dir / "other", stem);
                 fs::copy_file(from, out / from.filename());
             }
             fs::copy_file(dir / "other" / "checkpoint.json", out / "checkpoint.json", fs::copy_options::overwrite_existing);
         },
         "another scene"},
        {"bed_as_checkpoint",
         [&](const fs::path& out) {
             fs::copy_file(smallBed(), generationFile(out, "checkpoint_"), fs::copy_options::overwrite_existing);
         },
         "changed or damaged"},
        {"end_step_x",
         [&](const fs::path& out) {
             writeText(out / "run.json", std::regex_replace(readText(out / "run.json"), std::regex("\"end_step\": [0-9]+"),
                                                            "\"end_step\": \"x\""));
         },
         "end_step"},
        {"end_step_1e300",
         [&](const fs::path& out) {
             writeText(out / "run.json", std::regex_replace(readText(out / "run.json"), std::regex("\"end_step\": [0-9]+"),
                                                            "\"end_step\": 1e300"));
         },
         "end_step"},
        {"garbage_row",
         [&](const fs::path& out) {
             std::string text = readText(out / "timeseries.csv");
             const size_t row5 = [&] {
                 size_t at = 0;
                 for (int k = 0; k < 5; ++k) at = text.find('\n', at) + 1;
                 return at;
             }();
             text.replace(row5, text.find('\n', row5) - row5, "1,garbage,3");
             writeText(out / "timeseries.csv", text);
         },
         "timeseries.csv"},
        {"bit_flipped_fields",
         [&](const fs::path& out) {
             const fs::path fields = generationFile(out, "fields_");
             std::string bytes = readText(fields);
             bytes[bytes.size() / 2] ^= 0x10;
             writeText(fields, bytes);
         },
         "changed or damaged"},
        {"edited_scene",
         [&](const fs::path& out) {
             writeText(out / "scene.toml", std::regex_replace(readText(out / "scene.toml"), std::regex("tip_depth = [0-9.e+-]+"),
                                                              "tip_depth = 2.0"));
         },
         "not the scene run.json was written for"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        const fs::path out = dir / c.name;
        fs::copy(dir / "base", out, fs::copy_options::recursive);
        c.damage(out);
        const auto before = folderBytes(out);
        const auto resumed = furrow("run --resume " + quote(out) + " -q", dir);
        EXPECT_NE(resumed.code, 0);
        EXPECT_NE(resumed.code, 99);
        EXPECT_EQ(countLines(resumed.err), 1) << resumed.err;
        EXPECT_NE(resumed.err.find(c.expected), std::string::npos) << resumed.err;
        EXPECT_FALSE(fs::exists(out / "summary.json"));
        EXPECT_TRUE(folderBytes(out) == before) << "the refused resume changed the folder";
    }
    // The undamaged folder resumes.
    const auto resumed = furrow("run --resume " + quote(dir / "base") + " -q", dir);
    EXPECT_EQ(resumed.code, 0) << resumed.err;
}

// Issue 15 item 4: a run holds its folder; a second process (a --resume, a --force) is refused with
// the holder's pid and touches nothing; once the holder ends, the folder is free.
TEST(RunFolder, ASecondProcessIsRefusedWithTheHoldersPid) {
    const auto dir = scratch("lock");
    writeText(dir / "s.toml", smallScene(1.0, smallBed()));
    const fs::path out = dir / "out";
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const std::string scenePath = (dir / "s.toml").string(), outPath = out.string();
        ::execl(FURROW_BINARY, FURROW_BINARY, "run", scenePath.c_str(), "-o", outPath.c_str(), "-q", static_cast<char*>(nullptr));
        std::_Exit(127);
    }
    // Hold the run still once it has written its first checkpoint.
    for (int i = 0; i < 1000 && !fs::exists(out / "checkpoint.json"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ::kill(pid, SIGSTOP);
    const bool running = fs::exists(out / "checkpoint.json") && !fs::exists(out / "summary.json");
    if (running) {
        const auto before = folderBytes(out);
        const std::string holder = "in use by process " + std::to_string(pid);
        const auto resumed = furrow("run --resume " + quote(out) + " -q", dir);
        EXPECT_EQ(resumed.code, 1) << resumed.err;
        EXPECT_NE(resumed.err.find(holder), std::string::npos) << resumed.err;
        const auto forced = furrow("run " + quote(dir / "s.toml") + " -o " + quote(out) + " -q --force", dir);
        EXPECT_EQ(forced.code, 1) << forced.err;
        EXPECT_NE(forced.err.find(holder), std::string::npos) << forced.err;
        EXPECT_TRUE(folderBytes(out) == before) << "a refused process changed the folder";
    }
    ::kill(pid, SIGCONT);
    ::kill(pid, SIGINT);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (!running) GTEST_SKIP() << "the run ended before it could be held";
    ASSERT_TRUE(WIFEXITED(status));
    if (WEXITSTATUS(status) == 130) {  // interrupted: the lock went with the process
        const auto resumed = furrow("run --resume " + quote(out) + " -q", dir);
        EXPECT_EQ(resumed.code, 0) << resumed.err;
    }
    EXPECT_TRUE(fs::exists(out / "summary.json"));
}

// Issue 15 item 7: --force removes furrow's snapshots and keeps the user's files in snapshots/; a
// resume after the user deleted snapshots/ recreates it.
TEST(RunFolder, ForceKeepsTheUsersSnapshotsFilesAndResumeRecreatesTheFolder) {
    const auto dir = scratch("snapshots");
    writeText(dir / "s.toml", smallScene(0.35, smallBed()));
    const std::string scene = quote(dir / "s.toml");
    const fs::path out = dir / "out";
    ASSERT_EQ(furrow("run " + scene + " -o " + quote(out) + " -q", dir).code, 0);
    writeText(out / "snapshots" / "notes.txt", "keep me");
    writeText(out / "snapshots" / "particles_0000009999.vtp", "an old snapshot");
    const auto forced = furrow("run " + scene + " -o " + quote(out) + " -q --force", dir);
    ASSERT_EQ(forced.code, 0) << forced.err;
    EXPECT_EQ(readText(out / "snapshots" / "notes.txt"), "keep me");
    EXPECT_FALSE(fs::exists(out / "snapshots" / "particles_0000009999.vtp"));
    EXPECT_TRUE(fs::exists(out / "snapshots" / "particles_0000001000.vtp"));

    const fs::path crashed = dir / "crashed";
    ASSERT_EQ(furrow("run " + scene + " -o " + quote(crashed) + " -q --crash-at-step 1200", dir).code, 99);
    fs::remove_all(crashed / "snapshots");
    const auto resumed = furrow("run --resume " + quote(crashed) + " -q", dir);
    EXPECT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_TRUE(fs::is_directory(crashed / "snapshots"));
}

// Issue 14 item 10: missing parent folders of -o are created (the README's -o runs/x on a fresh
// checkout); one that cannot be made is refused with the reason.
TEST(RunFolder, MissingParentFoldersAreCreated) {
    const auto dir = scratch("parents");
    writeText(dir / "s.toml", smallScene(0.05, smallBed()));
    const auto relative = shell("cd " + quote(dir) + " && \"$F\" run s.toml -o runs/x -q", dir);
    EXPECT_EQ(relative.code, 0) << relative.err;
    EXPECT_TRUE(fs::exists(dir / "runs" / "x" / "summary.json"));
    const auto deep = furrow("run " + quote(dir / "s.toml") + " -o " + quote(dir / "a" / "b" / "c") + " -q", dir);
    EXPECT_EQ(deep.code, 0) << deep.err;
    EXPECT_TRUE(fs::exists(dir / "a" / "b" / "c" / "summary.json"));
    writeText(dir / "file", "x");
    const auto blocked = furrow("run " + quote(dir / "s.toml") + " -o " + quote(dir / "file" / "y" / "z") + " -q", dir);
    EXPECT_EQ(blocked.code, 3);
    EXPECT_NE(blocked.err.find("is a file, not a folder"), std::string::npos) << blocked.err;
}

// Issue 14 item 14: the final state is snapshotted whether or not its step is a multiple of
// snapshot_interval.
TEST(RunFolder, TheFinalStateIsAlwaysSnapshotted) {
    const auto dir = scratch("final_snapshot");
    writeText(dir / "s.toml", smallScene(0.35, smallBed()));
    ASSERT_EQ(furrow("run " + quote(dir / "s.toml") + " -o " + quote(dir / "out") + " -q", dir).code, 0);
    std::smatch match;
    const std::string summary = readText(dir / "out" / "summary.json");
    ASSERT_TRUE(std::regex_search(summary, match, std::regex("\"final_step\": ([0-9]+)")));
    const long long finalStep = std::stoll(match[1]);
    ASSERT_NE(finalStep % 1000, 0) << "the test needs a final step off the snapshot interval";
    char name[64];
    std::snprintf(name, sizeof name, "particles_%010lld.vtp", finalStep);
    EXPECT_TRUE(fs::exists(dir / "out" / "snapshots" / name)) << name;
}

}  // namespace
