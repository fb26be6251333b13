// The furrow command line, run as a program: bad input (clear error, non-zero exit, no output),
// a tiny run end to end with every output, resume after a crash and after SIGINT (bit-identical),
// coarse-grained fields ([fields]) and their resume, --set overrides.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

#include <sys/wait.h>

#include "bed_file.h"
#include "furrow/analysis/friction.h"
#include "furrow/analysis/shear_band.h"
#include "furrow/analysis/statistics.h"
#include "furrow/analysis/steady.h"
#include "run_folder.h"
#include "process_support.h"
#include "vti_reader.h"
#include "state_file_support.h"
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using furrow::testing::furrow;
using furrow::testing::readText;
using furrow::testing::Result;
using furrow::testing::shell;
using furrow::testing::writeText;

fs::path scratch(const std::string& name) { return furrow::testing::scratch("cli", name); }

/// A small bed (100 grains, L = 12 d) and a short plow run; total time and intervals are arguments.
std::string tinyScene(double totalTime, const std::string& bed, const std::string& extra = "") {
    std::ostringstream text;
    text << "name = \"tiny\"\n"
         << "[grains]\ncount = 100\n"
         << "[domain]\nlength = 12.0\n"
         << "[numerics]\nthreads = 2\nmax_overlap_fraction = 1.0\n"
         << "[preparation]\nsettled_kinetic_energy = 1e-2\nmax_settle_time = 60.0\n"
         << "[plow]\nlength = 3.0\ntip_depth = 1.0\nlowering_speed = 1.0\nstart_clearance = 0.5\n"
         << "[run]\ntotal_time = " << totalTime << "\nsample_interval = 10\ncheckpoint_interval = 2000\n"
         << "snapshot_interval = 3000\n"
         << extra;
    if (!bed.empty()) text << "[bed]\nfile = \"" << bed << "\"\n";
    return text.str();
}

/// A prepared tiny bed, shared by the tests (prepared once, atomically published).
std::string tinyBed() { return furrow::testing::preparedBed("cli_tiny_bed", tinyScene(1, "")); }

std::string jsonString(const std::string& json, const std::string& key) {
    std::smatch match;
    if (std::regex_search(json, match, std::regex("\"" + key + "\": \"([^\"]*)\""))) return match[1];
    return "";
}

int countLines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

/// A bed's grains drift up to half the skin past [0, L) between list builds (a prepared bed is saved
/// as it lies): such a bed loads; one from a shorter domain is refused.
TEST(Cli, BedWithinTheSkinOfThePeriodLoadsAndAShorterDomainsBedIsRefused) {
    const auto dir = scratch("bed_slack");
    furrow::State bed = furrow::loadState(tinyBed());
    // The whole bed moved along the period until its rightmost body is 0.07 d past L = 12 (skin 0.15).
    const double shift = 12.0 + 0.07 - *std::max_element(bed.x.begin(), bed.x.end());
    for (double& x : bed.x) x += shift;
    for (double& x : bed.listReferenceX) x += shift;
    furrow::saveState(bed, (dir / "drifted.state").string());
    writeText(dir / "s.toml", tinyScene(0.2, (dir / "drifted.state").string()));
    const auto ok = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "out").string() + "' -q", dir);
    EXPECT_EQ(ok.code, 0) << ok.err;
    writeText(dir / "short.toml", tinyScene(0.2, (dir / "drifted.state").string()));
    std::string text = readText(dir / "short.toml");
    text.replace(text.find("length = 12.0"), 13, "length = 11.0");
    writeText(dir / "short.toml", text);
    const auto refused = furrow("run '" + (dir / "short.toml").string() + "' -o '" + (dir / "out2").string() + "' -q", dir);
    EXPECT_EQ(refused.code, 1);
    EXPECT_NE(refused.err.find("wider than domain.length"), std::string::npos) << refused.err;
    EXPECT_FALSE(fs::exists(dir / "out2"));
}

// Issue 15, item 2: a bed or checkpoint whose checksum is valid but whose content is not (a short
// array, an empty radius array, a NaN or huge coordinate, ...) is refused with exit code 3 and a
// message naming the problem, written in the format furrow read before (version 2, where each of
// these crashed the engine) and in the current one.
TEST(Cli, StateFilesWithAValidChecksumButBadContentAreRefused) {
    const auto dir = scratch("bad_state");
    const furrow::State bed = furrow::loadState(tinyBed());
    // A checkpoint to spoil: a short run stopped before its end (no summary.json).
    writeText(dir / "s.toml", tinyScene(1.0, tinyBed()));
    const auto crashed = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "run").string() + "' -q --crash-at-step 2500", dir);
    ASSERT_EQ(crashed.code, 99) << crashed.err;
    // The committed checkpoint file (checkpoint.json names its generation; io/run_folder.h).
    const std::string manifest = readText(dir / "run" / "checkpoint.json");
    std::smatch generation;
    ASSERT_TRUE(std::regex_search(manifest, generation, std::regex("\"generation\": ([0-9]+)")));
    char stateName[64];
    std::snprintf(stateName, sizeof stateName, "checkpoint_%06d.state", std::stoi(generation[1]));
    const fs::path checkpointPath = dir / "run" / stateName;
    const furrow::State checkpoint = furrow::loadState(checkpointPath.string());
    // A spoiled checkpoint committed with its own size and hash (as a furrow with a bug would write it),
    // so that the resume gets past checkpoint.json to the state's content checks.
    auto commit = [&](const std::vector<char>& bytes) {
        furrow::testing::writeStateBytes(checkpointPath.string(), bytes);
        const std::string text(bytes.begin(), bytes.end());
        std::string updated = std::regex_replace(manifest, std::regex("\"state_bytes\": [0-9]+"),
                                                 "\"state_bytes\": " + std::to_string(bytes.size()));
        char hash[24];
        std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(furrow::fnv1a(text)));
        updated = std::regex_replace(updated, std::regex("\"state_hash\": \"[0-9a-f]+\""), std::string("\"state_hash\": \"") + hash + "\"");
        writeText(dir / "run" / "checkpoint.json", updated);
    };
    ASSERT_GT(checkpoint.plowDiskCount, 0);
    int index = 0;
    for (const auto& defect : furrow::testing::stateDefects()) {
        for (int version : {2, 3}) {
            auto bytesOf = [&](furrow::State state) {
                defect.apply(state);
                return version == 2 ? furrow::testing::wrapStatePayload(2, furrow::testing::legacyV2Payload(state))
                                    : furrow::stateFileBytes(state);
            };
            const std::string tag = std::string(defect.what) + " (version " + std::to_string(version) + ")";
            const fs::path badBed = dir / ("bed" + std::to_string(index) + ".state");
            furrow::testing::writeStateBytes(badBed.string(), bytesOf(bed));
            writeText(dir / "bad.toml", tinyScene(0.2, badBed.string()));
            const auto run = furrow("run '" + (dir / "bad.toml").string() + "' -o '" + (dir / ("out" + std::to_string(index))).string() + "' -q", dir);
            EXPECT_EQ(run.code, 3) << tag << ": " << run.err;
            EXPECT_NE(run.err.find(defect.named), std::string::npos) << tag << ": " << run.err;
            EXPECT_NE(run.err.find(badBed.filename().string()), std::string::npos) << tag << ": " << run.err;

            commit(bytesOf(checkpoint));
            const auto resumed = furrow("run --resume '" + (dir / "run").string() + "' -q", dir);
            EXPECT_EQ(resumed.code, 3) << tag << ": " << resumed.err;
            EXPECT_NE(resumed.err.find(defect.named), std::string::npos) << tag << ": " << resumed.err;
            EXPECT_NE(resumed.err.find(stateName), std::string::npos) << tag << ": " << resumed.err;
            ++index;
        }
    }
}

TEST(Cli, HelpOnEverySubcommand) {
    const auto dir = scratch("help");
    for (const char* sub : {"", "run ", "info ", "prepare "}) {
        const auto result = furrow(std::string(sub) + "--help", dir);
        EXPECT_EQ(result.code, 0) << sub;
        EXPECT_NE(result.out.find("Usage"), std::string::npos) << sub << result.out;
    }
    const auto unknown = furrow("run --frobnicate", dir);
    EXPECT_EQ(unknown.code, 1);
    EXPECT_EQ(countLines(unknown.err), 1) << unknown.err;
}

TEST(Cli, BadInputIsRefusedWithOneLineAndNoOutput) {
    const auto dir = scratch("bad");
    struct Case {
        const char* name;
        std::string text;
        const char* expected;
    };
    const std::string grains = "[domain]\nfloor = \"none\"\ngravity = 0.0\n[plow]\nenabled = false\n"
                               "[[grains.list]]\nx = 1.0\ny = 1.0\n";
    const Case cases[] = {
        {"malformed", "[plow]\nangle = \n", "bad.toml:2: malformed TOML"},
        {"unknown", "[plow]\nangel = 30\n", "did you mean plow.angle?"},
        {"type", "[material]\nstiffness = \"hard\"\n", "material.stiffness must be a number"},
        {"stiffness", "[material]\nstiffness = -1e4\n", "bad.toml:2: material.stiffness = -10000"},
        {"friction", "[material]\nfriction = -0.3\n", "bad.toml:2: material.friction = -0.3"},
        {"angle", "[plow]\nangle = 200\n", "bad.toml:2: plow.angle = 200"},
        {"zero", "[grains]\ncount = 0\n", "bad.toml:2: grains.count = 0"},
        {"poly", "[grains]\npolydispersity = 2\n", "grains.polydispersity = 2"},
        {"both", "[material]\neta = 7.085\nrestitution = 0.8\n", "both given"},
        {"unstable", "[numerics]\ndt_over_tau = 0.9\n", "past the velocity-Verlet stability limit"},
        {"overlap", grains + "[[grains.list]]\nx = 1.5\ny = 1.0\n", "overlap by 0.5 d"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        writeText(dir / "bad.toml", c.text);
        const fs::path out = dir / (std::string("out_") + c.name);
        const auto result = furrow("run '" + (dir / "bad.toml").string() + "' -o '" + out.string() + "' -q", dir);
        EXPECT_EQ(result.code, 1);
        EXPECT_EQ(countLines(result.err), 1) << result.err;
        EXPECT_NE(result.err.find(c.expected), std::string::npos) << result.err;
        EXPECT_FALSE(fs::exists(out)) << "partial output left";
        // info refuses the same scenes, except the unstable one (which info describes).
        if (std::string(c.name) != "unstable") {
            EXPECT_EQ(furrow("info '" + (dir / "bad.toml").string() + "'", dir).code, 1);
        }
    }
    // A missing scene file.
    EXPECT_EQ(furrow("run '" + (dir / "missing.toml").string() + "' -o '" + (dir / "o").string() + "'", dir).code, 1);
}

TEST(Cli, UnstableTimeStepRunsOnlyWhenAllowed) {
    const auto dir = scratch("unstable");
    writeText(dir / "s.toml", "[numerics]\ndt_over_tau = 0.7\n[domain]\nfloor = \"none\"\ngravity = 0.0\n[plow]\nenabled = false\n"
                              "[[grains.list]]\nx = 1.0\ny = 1.0\nvx = 1.0\n[[grains.list]]\nx = 3.0\ny = 1.0\nvx = -1.0\n"
                              "[run]\ntotal_time = 3.0\n");
    const auto info = furrow("info '" + (dir / "s.toml").string() + "'", dir);
    EXPECT_EQ(info.code, 0);
    EXPECT_NE(info.out.find("UNSTABLE"), std::string::npos) << info.out;
    EXPECT_EQ(furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "a").string() + "' -q", dir).code, 1);
    const auto allowed = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "b").string() + "' -q --allow-unstable", dir);
    EXPECT_NE(allowed.code, 1) << allowed.err;  // runs: completes, or stops with a blow-up message (2)
    if (allowed.code == 2) {
        EXPECT_NE(allowed.err.find("blew up"), std::string::npos) << allowed.err;
    }
}

TEST(Cli, OutputFolderThatExistsOrCannotBeWritten) {
    const auto dir = scratch("folder");
    writeText(dir / "s.toml", "[domain]\nfloor = \"none\"\ngravity = 0.0\n[plow]\nenabled = false\n"
                              "[[grains.list]]\nx = 1.0\ny = 1.0\n[run]\ntotal_time = 0.1\n");
    const std::string scene = "'" + (dir / "s.toml").string() + "'";
    fs::create_directories(dir / "exists");
    writeText(dir / "exists" / "notes.txt", "keep me");
    auto result = furrow("run " + scene + " -o '" + (dir / "exists").string() + "' -q", dir);
    EXPECT_EQ(result.code, 1);
    EXPECT_NE(result.err.find("exists; pass --force"), std::string::npos) << result.err;
    EXPECT_FALSE(fs::exists(dir / "exists" / "timeseries.csv"));
    result = furrow("run " + scene + " -o '" + (dir / "exists").string() + "' -q --force", dir);
    EXPECT_EQ(result.code, 0) << result.err;
    EXPECT_TRUE(fs::exists(dir / "exists" / "summary.json"));
    EXPECT_EQ(readText(dir / "exists" / "notes.txt"), "keep me");
    // A folder below a regular file cannot be created (holds even when run as root).
    writeText(dir / "file", "x");
    result = furrow("run " + scene + " -o '" + (dir / "file" / "out").string() + "' -q", dir);
    EXPECT_EQ(result.code, 3);
    EXPECT_EQ(countLines(result.err), 1) << result.err;
    EXPECT_NE(result.err.find("cannot create output folder"), std::string::npos) << result.err;
}

TEST(Cli, InfoDescribesTheScene) {
    const auto dir = scratch("info");
    const auto result = furrow(std::string("info '") + FURROW_SOURCE_DIR + "/assets/scenes/paper.toml'", dir);
    ASSERT_EQ(result.code, 0) << result.err;
    for (const char* expected : {"20000", "tau", "eta", "grain-grain", "grain-plow", "grain-floor", "dt/tau", "margin",
                                 "steps", "wall time", "measured: ", "fields", "100 x 60 cells",
                                 "of samples", "rough: the upper end is 2.0x"})
        EXPECT_NE(result.out.find(expected), std::string::npos) << expected << "\n" << result.out;
    // The estimate is a range (issue 14 item 15: 14 s predicted, 22 s taken): "about A to B", B = 2 A here.
    EXPECT_TRUE(std::regex_search(result.out, std::regex("wall time +about .+ to .+ for the run"))) << result.out;
    const auto fixed = furrow(std::string("info --no-calibrate '") + FURROW_SOURCE_DIR + "/assets/scenes/paper.toml'", dir);
    ASSERT_EQ(fixed.code, 0) << fixed.err;
    EXPECT_NE(fixed.out.find("assumed (--no-calibrate)"), std::string::npos) << fixed.out;
}

TEST(Cli, TinyRunWritesEveryOutput) {
    const auto dir = scratch("tiny");
    writeText(dir / "s.toml", tinyScene(2.0, tinyBed()));
    const auto result = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "out").string() + "' -q", dir);
    ASSERT_EQ(result.code, 0) << result.err;
    const fs::path out = dir / "out";
    for (const char* name : {"scene.toml", "timeseries.csv", "summary.json", "spectra.csv", "checkpoint.json"})
        EXPECT_TRUE(fs::exists(out / name)) << name;
    for (const auto& entry : fs::recursive_directory_iterator(out))
        EXPECT_EQ(entry.path().string().find(".partial"), std::string::npos) << entry.path();

    // The time series: header, one row per 10 steps, no NaN.
    const std::string series = readText(out / "timeseries.csv");
    EXPECT_EQ(series.find("nan"), std::string::npos);
    EXPECT_EQ(series.substr(0, 20), "time,step,plow_tip_x");
    const int steps = static_cast<int>(std::llround(2.0 / (0.01 * 3.14159265358979 * std::sqrt(1 / 2e4))));
    EXPECT_NEAR(countLines(series), 1 + steps / 10 + 1, 2);

    // The summary: steady state, error bars, residual, slopes, version, hash, the scene.
    const std::string summary = readText(out / "summary.json");
    for (const char* key : {"\"steady_state\"", "\"drag_force\": {\"mean\"", "\"error\"", "\"energy_balance\"",
                            "\"lift_slope\"", "\"furrow_version\"", "\"furrow_commit\"", "\"scene\"", "\"fields\""})
        EXPECT_NE(summary.find(key), std::string::npos) << key;
    EXPECT_EQ(summary.find("nan"), std::string::npos);
    EXPECT_EQ(jsonString(summary, "state_hash").size(), 16u);
    EXPECT_NE(result.out.find(jsonString(summary, "state_hash")), std::string::npos);

    // The scene as run reads back as a scene.
    writeText(dir / "again.toml", readText(out / "scene.toml"));
    EXPECT_EQ(furrow("info '" + (dir / "again.toml").string() + "'", dir).code, 0);

    // Snapshots at steps 0, 3000, 6000 (and 9000 if the run reaches it), binary (appended raw): parse one
    // back; particles.pvd lists them all with their times (issue 14 item 12).
    std::vector<fs::path> snapshots;
    for (const auto& entry : fs::directory_iterator(out / "snapshots"))
        if (entry.path().extension() == ".vtp") snapshots.push_back(entry.path());
    std::sort(snapshots.begin(), snapshots.end());
    ASSERT_GE(snapshots.size(), 3u);
    const auto vtp = furrow::testing::readVtp(snapshots[1].string());
    EXPECT_EQ(vtp.format, "appended");
    EXPECT_GT(vtp.points, 100);  // grains + floor + plow disks
    ASSERT_EQ(vtp.pointData.count("radius"), 1u);
    EXPECT_EQ(vtp.pointData.at("radius").values.size(), static_cast<size_t>(vtp.points));
    for (double r : vtp.pointData.at("radius").values) EXPECT_GT(r, 0.0);
    for (const char* name : {"velocity", "spin", "contact_count", "id", "kind"}) EXPECT_EQ(vtp.pointData.count(name), 1u) << name;
    EXPECT_EQ(vtp.pointData.at("velocity").values.size(), 3u * vtp.points);
    ASSERT_EQ(vtp.pointsArray.count("Points"), 1u);
    EXPECT_EQ(vtp.pointsArray.at("Points").values.size(), 3u * vtp.points);
    ASSERT_EQ(vtp.fieldData.count("TIME"), 1u);
    const auto pvd = furrow::testing::readVtkXml((out / "snapshots" / "particles.pvd").string());
    EXPECT_EQ(pvd.root.attribute("type"), "Collection");
    const auto& sets = pvd.root.child("Collection").children;
    ASSERT_EQ(sets.size(), snapshots.size());
    for (size_t k = 0; k < sets.size(); ++k) {
        EXPECT_EQ(sets[k].attribute("file"), snapshots[k].filename().string());
        EXPECT_DOUBLE_EQ(std::stod(sets[k].attribute("timestep")), furrow::testing::readVtp(snapshots[k].string()).fieldData.at("TIME").values.at(0));
    }
}

TEST(Cli, ResumeAfterACrashIsBitIdentical) {
    const auto dir = scratch("resume");
    writeText(dir / "s.toml", tinyScene(2.0, tinyBed()));
    const std::string scene = "'" + (dir / "s.toml").string() + "'";
    const auto straight = furrow("run " + scene + " -o '" + (dir / "straight").string() + "' -q", dir);
    ASSERT_EQ(straight.code, 0) << straight.err;

    // Crash at step 5000 (no flush, no checkpoint): the last checkpoint is at step 4000.
    const auto crashed = furrow("run " + scene + " -o '" + (dir / "crashed").string() + "' -q --crash-at-step 5000", dir);
    ASSERT_EQ(crashed.code, 99) << crashed.err;
    EXPECT_FALSE(fs::exists(dir / "crashed" / "summary.json"));
    EXPECT_EQ(furrow("run " + scene + " -o '" + (dir / "crashed").string() + "' -q", dir).code, 1);  // exists
    const auto resumed = furrow("run --resume '" + (dir / "crashed").string() + "' -q", dir);
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_NE(resumed.err.find("resuming"), std::string::npos);

    const std::string a = readText(dir / "straight" / "summary.json"), b = readText(dir / "crashed" / "summary.json");
    EXPECT_EQ(jsonString(a, "state_hash"), jsonString(b, "state_hash"));
    EXPECT_FALSE(jsonString(a, "state_hash").empty());
    EXPECT_TRUE(readText(dir / "straight" / "timeseries.csv") == readText(dir / "crashed" / "timeseries.csv"));
    EXPECT_TRUE(readText(dir / "straight" / "spectra.csv") == readText(dir / "crashed" / "spectra.csv"));
    // A complete run is not resumed again.
    EXPECT_EQ(furrow("run --resume '" + (dir / "crashed").string() + "' -q", dir).code, 1);
}

// A free blade on the tiny bed (L = 12 d, v = 4: a lap every 3 time units): surface.csv holds lap 0 and a
// profile per lap on power-of-two columns, summary.json the ripples' per-lap lists and growth, surface.png
// the space-time picture; a run crashed between laps resumes to the same surface.csv.
TEST(Cli, FreeBladeRunWritesTheSurfaceOncePerLapAndResumesIt) {
    const auto dir = scratch("washboard");
    writeText(dir / "s.toml", tinyScene(10.0, tinyBed()));
    const std::string scene = "'" + (dir / "s.toml").string() + "' --set plow.mode='\"free\"' --set plow.blade_mass=10";
    const auto straight = furrow("run " + scene + " -o '" + (dir / "straight").string() + "' -q", dir);
    ASSERT_EQ(straight.code, 0) << straight.err;
    const std::string csv = readText(dir / "straight" / "surface.csv");
    ASSERT_EQ(csv.rfind("lap,time,x,h,road\n", 0), 0u) << csv.substr(0, 80);
    // 16 columns of 0.75 d (the first power of two no wider than 1 d), laps 0..3.
    EXPECT_EQ(countLines(csv), 1 + 4 * 16);
    EXPECT_NE(csv.find("\n3,"), std::string::npos);
    const std::string summary = readText(dir / "straight" / "summary.json");
    EXPECT_NE(summary.find("\"plow_mode\": \"free\""), std::string::npos);
    EXPECT_NE(summary.find("\"growth_rate_per_lap\""), std::string::npos);
    EXPECT_NE(summary.find("\"wavelength\": ["), std::string::npos);
    EXPECT_NE(summary.find("\"drift_per_lap\""), std::string::npos);
    EXPECT_NE(summary.find("\"drift\": [null, "), std::string::npos);
    EXPECT_TRUE(fs::exists(dir / "straight" / "surface.png"));

    const auto crashed = furrow("run " + scene + " -o '" + (dir / "crashed").string() + "' -q --crash-at-step 30000", dir);
    ASSERT_EQ(crashed.code, 99) << crashed.err;
    const auto resumed = furrow("run --resume '" + (dir / "crashed").string() + "' -q", dir);
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_TRUE(readText(dir / "crashed" / "surface.csv") == csv);
    EXPECT_EQ(jsonString(readText(dir / "crashed" / "summary.json"), "state_hash"), jsonString(summary, "state_hash"));
}

TEST(Cli, SigintWritesACheckpointAndTheRunResumesBitIdentically) {
    const auto dir = scratch("sigint");
    writeText(dir / "s.toml", tinyScene(6.0, tinyBed()));
    const fs::path out = dir / "out";
    const auto straight = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "straight").string() + "' -q", dir);
    ASSERT_EQ(straight.code, 0) << straight.err;
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const std::string scenePath = (dir / "s.toml").string(), outPath = out.string();
        ::execl(FURROW_BINARY, FURROW_BINARY, "run", scenePath.c_str(), "-o", outPath.c_str(), "-q", static_cast<char*>(nullptr));
        std::_Exit(127);
    }
    // Wait until the run has started stepping (its first checkpoint exists), then interrupt it.
    for (int i = 0; i < 400 && !fs::exists(out / "checkpoint.json"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ::kill(pid, SIGINT);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    if (WEXITSTATUS(status) == 0) GTEST_SKIP() << "the run finished before the signal arrived";
    EXPECT_EQ(WEXITSTATUS(status), 130);
    EXPECT_FALSE(fs::exists(out / "summary.json"));
    EXPECT_TRUE(fs::exists(out / "checkpoint.json"));
    const std::string series = readText(out / "timeseries.csv");
    EXPECT_EQ(series.back(), '\n');  // flushed whole rows
    const auto resumed = furrow("run --resume '" + out.string() + "' -q", dir);
    EXPECT_EQ(resumed.code, 0) << resumed.err;
    ASSERT_TRUE(fs::exists(out / "summary.json"));
    // The SIGINT checkpoint is at an arbitrary step, yet the resumed run is the uninterrupted one.
    const std::string a = readText(dir / "straight" / "summary.json"), b = readText(out / "summary.json");
    EXPECT_FALSE(jsonString(a, "state_hash").empty());
    EXPECT_EQ(jsonString(a, "state_hash"), jsonString(b, "state_hash"));
    EXPECT_TRUE(readText(dir / "straight" / "timeseries.csv") == readText(out / "timeseries.csv"));
}

/// The [fields] section of the tiny scene: plow frame around the tip, a sample every 50 steps.
/// The number after "key": in summary.json (the first occurrence after `after`).
double jsonNumberAfter(const std::string& json, const std::string& after, const std::string& key) {
    const auto from = json.find("\"" + after + "\"");
    EXPECT_NE(from, std::string::npos) << after;
    const auto at = json.find("\"" + key + "\": ", from);
    EXPECT_NE(at, std::string::npos) << key;
    return std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

/// summary.json holds what the analysis library computes from timeseries.csv: the steady window (at
/// depth, a lap of L / v = 3, MSER-5 on lift, drag and the masses), the block means and mu_eff; and
/// `furrow run` prints the same numbers in its closing table.
TEST(Cli, SummaryJsonIsTheAnalysisLibraryOnTheTimeSeries) {
    const auto dir = scratch("summary_library");
    writeText(dir / "s.toml", tinyScene(7.0, tinyBed()));
    const auto result = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "out").string() + "' -q", dir);
    ASSERT_EQ(result.code, 0) << result.err;
    std::istringstream in(readText(dir / "out" / "timeseries.csv"));
    std::string line;
    std::getline(in, line);
    std::vector<std::string> names;
    {
        std::istringstream header(line);
        for (std::string name; std::getline(header, name, ',');) names.push_back(name);
    }
    std::vector<std::vector<double>> columns(names.size());
    while (std::getline(in, line)) {
        std::istringstream cells(line);
        size_t c = 0;
        for (std::string cell; std::getline(cells, cell, ',') && c < columns.size(); ++c) columns[c].push_back(std::stod(cell));
    }
    auto column = [&](const std::string& name) -> const std::vector<double>& {
        const auto at = std::find(names.begin(), names.end(), name);
        EXPECT_NE(at, names.end()) << name;
        return columns[static_cast<size_t>(at - names.begin())];
    };
    furrow::SteadyInput input;
    input.time = column("time");
    input.atDepth = column("at_depth");
    input.lapTime = 12.0 / 4.0;  // L / v of the tiny scene (default speed 4)
    for (const char* name : {"lift_force", "drag_force", "plowed_mass_geometric", "plowed_mass_area", "plowed_mass_momentum"})
        input.watched.push_back(column(name));
    const auto window = furrow::findSteadyWindow(input);
    ASSERT_TRUE(window.valid());
    const auto& time = column("time");
    EXPECT_GE(time[window.begin], time[window.depthStart] + 3.0 - 1e-9);
    auto rows = [&](const char* name) {
        const auto& c = column(name);
        return std::vector<double>(c.begin() + static_cast<std::ptrdiff_t>(window.begin), c.begin() + static_cast<std::ptrdiff_t>(window.end));
    };
    const std::string summary = readText(dir / "out" / "summary.json");
    // Numbers are written with 17 digits and read back exactly; the sums may round differently.
    EXPECT_DOUBLE_EQ(jsonNumberAfter(summary, "steady_state", "start"), time[window.begin]);
    EXPECT_DOUBLE_EQ(jsonNumberAfter(summary, "steady_state", "plow_at_depth"), time[window.depthStart]);
    const auto lift = furrow::blockAverage(rows("lift_force"), 10);
    EXPECT_NEAR(jsonNumberAfter(summary, "lift_force", "mean"), lift.mean, 1e-9 * std::fabs(lift.mean));
    EXPECT_NEAR(jsonNumberAfter(summary, "lift_force", "error"), lift.error, 1e-9 * lift.error);
    const auto mu = furrow::frictionRatioOfMeans(rows("lift_force"), rows("drag_force"), rows("plowed_mass_area"), 1.0, 10);
    EXPECT_NEAR(jsonNumberAfter(summary, "effective_friction", "area"), mu.value, 1e-9);
    EXPECT_NEAR(jsonNumberAfter(summary, "effective_friction_error", "area"), mu.error, 1e-9);
    // The closing table: the window and the same lift and mu_eff.
    EXPECT_NE(result.out.find("steady window"), std::string::npos) << result.out;
    char expected[64];
    std::snprintf(expected, sizeof expected, "%12.5g", mu.value);
    EXPECT_NE(result.out.find(std::string("mu_eff (M area)") + "        " + expected), std::string::npos) << result.out;
}

const char* kTinyFields = "[fields]\nx_min = -3.0\nx_max = 6.0\ny_min = -3.0\ny_max = 3.0\nwidth = 0.5\nsample_interval = 50\n";

/// fields.csv as rows of numbers (header checked).
std::vector<std::vector<double>> readFieldsCsv(const fs::path& path) {
    std::istringstream in(readText(path));
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line, "x,y,phi,vx,vy,shear_rate,pressure,sigma_xx,sigma_xy,sigma_yy,collisional_power,frictional_power,samples");
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line)) {
        std::vector<double> row;
        std::istringstream cells(line);
        for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
        rows.push_back(row);
    }
    return rows;
}

TEST(Cli, FieldsAreWrittenAndDoNotChangeTheRun) {
    const auto dir = scratch("fields");
    writeText(dir / "s.toml", tinyScene(4.0, tinyBed(), kTinyFields));
    const auto with = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "with").string() + "' -q", dir);
    ASSERT_EQ(with.code, 0) << with.err;
    const auto without = furrow("run '" + (dir / "s.toml").string() + "' -o '" + (dir / "without").string() +
                                    "' -q --set fields.enabled=false",
                                dir);
    ASSERT_EQ(without.code, 0) << without.err;
    EXPECT_FALSE(fs::exists(dir / "without" / "fields.csv"));
    const std::string summary = readText(dir / "with" / "summary.json");
    // Recording the contacts' powers for the sampled steps leaves the trajectory bit for bit.
    EXPECT_EQ(jsonString(summary, "state_hash"), jsonString(readText(dir / "without" / "summary.json"), "state_hash"));
    EXPECT_NE(summary.find("\"fields\": {\"csv\": \"fields.csv\", \"vti\": \"fields.vti\""), std::string::npos) << summary;
    EXPECT_NE(summary.find("\"nx\": 18, \"ny\": 12"), std::string::npos) << summary;
    std::smatch match;
    ASSERT_TRUE(std::regex_search(summary, match, std::regex("\"samples\": ([0-9]+), \"blocks_used\"")));
    const int samples = std::stoi(match[1]);
    EXPECT_GT(samples, 50);  // the steady window after the plow reaches its depth (t ~ 2 of 4, 90 samples)

    const auto rows = readFieldsCsv(dir / "with" / "fields.csv");
    ASSERT_EQ(rows.size(), 18u * 12u);
    double maxPhi = 0, dissipation = 0, minVx = 0;
    for (const auto& row : rows) {
        ASSERT_EQ(row.size(), 13u);
        for (double v : row) ASSERT_TRUE(std::isfinite(v));
        EXPECT_EQ(row[12], samples);
        maxPhi = std::max(maxPhi, row[2]);
        minVx = std::min(minVx, row[3]);
        dissipation += row[10] + row[11];
    }
    EXPECT_GT(maxPhi, 0.6);  // the bed under and ahead of the tip
    EXPECT_LT(maxPhi, 1.0);
    EXPECT_LT(minVx, -1.0);  // the bed streams past the plow at -v in the plow frame
    EXPECT_GT(dissipation, 0.0);  // the contacts' powers were recorded for the sampled steps
    const std::string vti = readText(dir / "with" / "fields.vti");
    for (const char* name : {"WholeExtent=\"0 18 0 12 0 0\"", "Name=\"phi\"", "Name=\"velocity\"", "Name=\"shear_rate\"",
                             "Name=\"pressure\"", "Name=\"frictional_power\"", "</VTKFile>"})
        EXPECT_NE(vti.find(name), std::string::npos) << name;

    // shear_band.csv is the analysis library's band of the written fields (plow frame, v = the scene's).
    std::vector<double> vx, phi;
    for (const auto& row : rows) {
        vx.push_back(row[3]);
        phi.push_back(row[2]);
    }
    const furrow::BandGrid grid{.originX = rows[0][0] - 0.25, .originY = rows[0][1] - 0.25, .cellSize = 0.5, .nx = 18, .ny = 12};
    const furrow::ShearBand band = furrow::shearBand(grid, vx, phi, 4.0);
    std::istringstream bandCsv(readText(dir / "with" / "shear_band.csv"));
    std::string line;
    std::getline(bandCsv, line);
    EXPECT_EQ(line, "x,surface,carried_top,upper,centre,lower,width,valid");
    int columns = 0, valid = 0, centres = 0;
    for (; std::getline(bandCsv, line); ++columns) {
        ASSERT_LT(columns, 18);
        const auto& expected = band.columns[static_cast<size_t>(columns)];
        const bool isValid = line.back() == '1';
        EXPECT_EQ(isValid, expected.valid) << line;
        valid += isValid;
        // The centre (c = 1/2) where the column has one: the tiny grid (3 d below the tip) holds the
        // carried top and the centre but not the bed at rest, so no column is a whole band here.
        std::vector<std::string> cells;
        std::istringstream split(line);
        for (std::string cell; std::getline(split, cell, ',');) cells.push_back(cell);
        ASSERT_GE(cells.size(), 5u) << line;
        EXPECT_EQ(cells[4].empty(), std::isnan(expected.centre)) << line;
        if (!cells[4].empty()) {
            EXPECT_NEAR(std::stod(cells[4]), expected.centre, 1e-6 * (1 + std::abs(expected.centre))) << line;
            ++centres;
        }
        if (isValid) {
            const std::string width = line.substr(0, line.rfind(','));
            EXPECT_NEAR(std::stod(width.substr(width.rfind(',') + 1)), expected.width, 1e-6 * (1 + expected.width)) << line;
        }
    }
    EXPECT_EQ(columns, 18);
    EXPECT_GT(centres, 5);
    EXPECT_EQ(valid, band.validColumns);
    EXPECT_NE(summary.find("\"shear_band\": {\"csv\": \"shear_band.csv\", \"columns\": " + std::to_string(valid)), std::string::npos)
        << summary;
}

TEST(Cli, FieldsSurviveAResume) {
    const auto dir = scratch("fields_resume");
    writeText(dir / "s.toml", tinyScene(4.0, tinyBed(), kTinyFields));
    const std::string scene = "'" + (dir / "s.toml").string() + "'";
    ASSERT_EQ(furrow("run " + scene + " -o '" + (dir / "straight").string() + "' -q", dir).code, 0);
    // Crash at step 15000: the last checkpoint (with its field blocks) is at 14000, inside the field samples.
    ASSERT_EQ(furrow("run " + scene + " -o '" + (dir / "crashed").string() + "' -q --crash-at-step 15000", dir).code, 99);
    EXPECT_NE(readText(dir / "crashed" / "checkpoint.json").find("\"fields\": 1"), std::string::npos);
    const auto resumed = furrow("run --resume '" + (dir / "crashed").string() + "' -q", dir);
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    const std::string a = readText(dir / "straight" / "summary.json"), b = readText(dir / "crashed" / "summary.json");
    EXPECT_EQ(jsonString(a, "state_hash"), jsonString(b, "state_hash"));
    // The same samples, the same averages (to rounding: a block split at the checkpoint is recombined).
    const auto x = readFieldsCsv(dir / "straight" / "fields.csv"), y = readFieldsCsv(dir / "crashed" / "fields.csv");
    ASSERT_EQ(x.size(), y.size());
    for (size_t r = 0; r < x.size(); ++r)
        for (size_t c = 0; c < x[r].size(); ++c)
            ASSERT_NEAR(x[r][c], y[r][c], 1e-9 * (1 + std::fabs(x[r][c]))) << "row " << r << " column " << c;
}

TEST(Cli, SetOverridesAreCheckedLikeTheFile) {
    const auto dir = scratch("set");
    writeText(dir / "s.toml", tinyScene(2.0, tinyBed()));
    const std::string scene = "'" + (dir / "s.toml").string() + "'";
    auto run = [&](const std::string& extra) { return furrow("run " + scene + " -o '" + (dir / "out").string() + "' -q " + extra, dir); };
    auto refused = [&](const std::string& extra, const std::string& expected) {
        const auto result = run(extra);
        EXPECT_EQ(result.code, 1) << extra;
        EXPECT_EQ(countLines(result.err), 1) << result.err;
        EXPECT_NE(result.err.find(expected), std::string::npos) << result.err;
        EXPECT_FALSE(fs::exists(dir / "out"));
    };
    refused("--set run.totl_time=1", "--set run.totl_time=1: unknown key run.totl_time; did you mean run.total_time?");
    refused("--set plow.angle=steep", "plow.angle must be a number, not a string");
    refused("--set material.stiffness=-1", "--set material.stiffness");
    refused("--set fields.frame=lagrange", "did you mean");
    refused("--set fields.x_max=40", "wider than domain.length");
    refused("--set total_time", "expected KEY=VALUE");
    const auto ok = run("--set run.total_time=0.5 --set fields.frame=lab --set fields.x_min=0 --set fields.x_max=12");
    ASSERT_EQ(ok.code, 0) << ok.err;
    const std::string asRun = readText(dir / "out" / "scene.toml");
    EXPECT_NE(asRun.find("total_time = 0.5"), std::string::npos) << asRun;
    EXPECT_NE(asRun.find("frame = \"lab\""), std::string::npos) << asRun;
    EXPECT_TRUE(fs::exists(dir / "out" / "fields.vti"));
    EXPECT_EQ(furrow("run --resume '" + (dir / "out").string() + "' --set run.total_time=9", dir).code, 1);
}

}  // namespace
