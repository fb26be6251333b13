// furrow sweep: the spec parser (points, names, shared beds; bad specs refused at their line with the
// nearest key), a sweep run as a user runs it (a failing point recorded while the others finish, the
// exit code, the table equal to the points' own summary.json, --collect, a different spec refused),
// and SIGINT during a sweep (a rerun resumes and ends with the uninterrupted sweep's state hashes).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "process_support.h"
#include "sweep.h"

namespace {

namespace fs = std::filesystem;
using furrow::testing::furrow;
using furrow::testing::readText;
using furrow::testing::writeText;

fs::path scratch(const std::string& name) { return furrow::testing::scratch("sweep", name); }

/// A small bed (100 grains, L = 12 d) and a short plow run.
std::string tinyScene(double totalTime) {
    std::ostringstream text;
    text << "name = \"tiny\"\n"
         << "[grains]\ncount = 100\n"
         << "[domain]\nlength = 12.0\n"
         << "[numerics]\nthreads = 1\nmax_overlap_fraction = 1.0\n"
         << "[preparation]\nsettled_kinetic_energy = 1e-2\nmax_settle_time = 60.0\n"
         << "[plow]\nlength = 3.0\ntip_depth = 1.0\nlowering_speed = 1.0\nstart_clearance = 0.5\n"
         << "[run]\ntotal_time = " << totalTime << "\nsample_interval = 10\ncheckpoint_interval = 2000\n";
    return text.str();
}

/// The message loadSweepSpec refuses a spec with ("" if it is accepted).
std::string refusal(const fs::path& dir, const std::string& spec, const std::vector<std::string>& sets = {}) {
    writeText(dir / "spec.toml", spec);
    try {
        furrow::loadSweepSpec((dir / "spec.toml").string(), sets);
    } catch (const furrow::SceneFileError& error) {
        return error.what();
    }
    return "";
}

/// sweep.csv as rows of named cells (quoted cells with commas handled).
std::vector<std::map<std::string, std::string>> readCsv(const fs::path& path) {
    std::istringstream in(readText(path));
    auto split = [](const std::string& line) {
        std::vector<std::string> cells(1);
        bool quoted = false;
        for (size_t i = 0; i < line.size(); ++i) {
            const char c = line[i];
            if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') cells.back() += '"', ++i;
            else if (c == '"') quoted = !quoted;
            else if (c == ',' && !quoted) cells.emplace_back();
            else cells.back() += c;
        }
        return cells;
    };
    std::string line;
    std::getline(in, line);
    const auto header = split(line);
    std::vector<std::map<std::string, std::string>> rows;
    while (std::getline(in, line)) {
        const auto cells = split(line);
        EXPECT_EQ(cells.size(), header.size()) << line;
        std::map<std::string, std::string> row;
        for (size_t k = 0; k < header.size() && k < cells.size(); ++k) row[header[k]] = cells[k];
        rows.push_back(row);
    }
    return rows;
}

/// A number as summary.json writes it: "KEY": VALUE, or "KEY": {"mean": VALUE, "error": ERROR}.
std::string summaryValue(const std::string& json, const std::string& key, const std::string& field = "") {
    std::smatch match;
    const std::string pattern = field.empty() ? "\"" + key + "\": \"?([^,}\"\\s]+)"
                                              : "\"" + key + "\": \\{[^}]*\"" + field + "\": ([^,}\\s]+)";
    if (std::regex_search(json, match, std::regex(pattern))) return match[1];
    return "<missing>";
}

TEST(SweepSpec, GridAndListedPointsWithReplicatesAndSharedBeds) {
    const auto dir = scratch("spec_points");
    writeText(dir / "tiny.toml", tinyScene(1));
    writeText(dir / "spec.toml", "scene = \"tiny.toml\"\nreplicates = 2\n[set]\nrun.total_time = 2\n"
                                 "[grid]\nplow.angle = [30, 60]\nplow.speed = [2.5, 4]\n"
                                 "[[points]]\nmaterial.friction = 0.5\nplow.angle = 45\n");
    const auto plan = furrow::loadSweepSpec((dir / "spec.toml").string(), {"plow.tip_depth=1.5"});
    ASSERT_EQ(plan.points.size(), 10u);  // (2 x 2 + 1) x 2 seeds
    EXPECT_EQ(plan.keys, (std::vector<std::string>{"plow.angle", "plow.speed", "material.friction", "preparation.seed"}));
    EXPECT_EQ(plan.points[0].name, "angle=30_speed=2.5_seed=1");
    EXPECT_EQ(plan.points[1].name, "angle=30_speed=2.5_seed=2");
    EXPECT_EQ(plan.points[3].name, "angle=30_speed=4_seed=2");
    EXPECT_EQ(plan.points[8].name, "angle=45_friction=0.5_seed=1");
    // Every swept key's value as the point runs it (the base scene's where the point does not set it).
    EXPECT_EQ(plan.points[8].values, (std::vector<std::string>{"45", "4", "0.5", "1"}));
    EXPECT_EQ(plan.points[0].values[2], "0.3");
    EXPECT_EQ(plan.baseOverrides, (std::vector<std::string>{"run.total_time=2", "plow.tip_depth=1.5"}));
    // The plow does not touch the bed: one bed per seed for the grid; friction settles another bed.
    EXPECT_EQ(plan.points[0].bed, plan.points[6].bed);
    EXPECT_EQ(plan.points[1].bed, plan.points[7].bed);
    EXPECT_NE(plan.points[0].bed, plan.points[1].bed);
    EXPECT_NE(plan.points[8].bed, plan.points[0].bed);
    EXPECT_FALSE(plan.points[0].bed.empty());
    // The point's scene: base, [set], --set, the point's values, and the shared bed.
    const auto scene = furrow::sweepPointScene(plan, 8, (dir / "out").string());
    EXPECT_EQ(scene.params.plow.angleOfAttack, 45.0);
    EXPECT_EQ(scene.params.material.friction, 0.5);
    EXPECT_EQ(scene.params.plow.tipDepth, 1.5);
    EXPECT_EQ(scene.run.totalTime, 2.0);
    EXPECT_EQ(scene.params.preparation.seed, 1u);
    EXPECT_EQ(scene.run.bedFile, (fs::absolute(dir / "out") / "beds" / plan.points[8].bed).lexically_normal().string());
    // The plan reads back as written.
    writeText(dir / "sweep_plan.toml", furrow::sweepPlanToToml(plan));
    const auto back = furrow::readSweepPlan(dir.string());
    ASSERT_EQ(back.points.size(), plan.points.size());
    EXPECT_EQ(back.points[8].overrides, plan.points[8].overrides);
    EXPECT_EQ(back.points[8].sceneHash, plan.points[8].sceneHash);
    EXPECT_EQ(back.keys, plan.keys);
}

TEST(SweepSpec, BadSpecsAreRefusedAtTheirLineWithTheNearestKey) {
    const auto dir = scratch("spec_bad");
    writeText(dir / "tiny.toml", tinyScene(1));
    const std::string spec = (dir / "spec.toml").string();
    auto expectHas = [](const std::string& message, const std::string& part) {
        EXPECT_NE(message.find(part), std::string::npos) << "message: " << message << "\nexpected: " << part;
    };
    // A misspelt swept key: the spec's file and line, the key, and the nearest scene key.
    std::string m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30]\nplow.angel = [30, 45]\n");
    expectHas(m, spec + ":4: grid.plow.angel: unknown key plow.angel; did you mean plow.angle?");
    m = refusal(dir, "scene = \"tiny.toml\"\n[[points]]\nmaterial.frition = 0.4\n");
    expectHas(m, spec + ":3: points[0].material.frition: unknown key material.frition; did you mean material.friction?");
    m = refusal(dir, "scene = \"tiny.toml\"\n[set]\nrun.total_tim = 3\n[grid]\nplow.angle = [30]\n");
    expectHas(m, spec + ":3: set.run.total_tim: unknown key run.total_tim; did you mean run.total_time?");
    // A misspelt section of the spec itself.
    m = refusal(dir, "scene = \"tiny.toml\"\n[gird]\nplow.angle = [30]\n");
    expectHas(m, spec + ":2: unknown key gird; did you mean grid?");
    // Values checked as --set checks them.
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, \"steep\"]\n");
    expectHas(m, spec + ":3: grid.plow.angle: plow.angle must be a number, not a string");
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = 30\n");
    expectHas(m, spec + ":3: grid.plow.angle: must be a non-empty array");
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, 30]\n");
    expectHas(m, "listed twice");
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30]\n[[points]]\nplow.angle = 30\n");
    expectHas(m, "points 0 and 1 are both named angle=30");
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30]\n[[points]]\nplow.angle = 30\nmaterial.friction = 0.3\n");
    expectHas(m, "point angle=30_friction=0.3 runs the same scene as point angle=30");
    m = refusal(dir, "scene = \"missing.toml\"\n[grid]\nplow.angle = [30]\n");
    expectHas(m, spec + ":1: scene = \"missing.toml\": no such file");
    m = refusal(dir, "scene = \"tiny.toml\"\n");
    expectHas(m, "no points");
    m = refusal(dir, "scene = \"tiny.toml\"\nreplicates = 2\n[grid]\npreparation.seed = [1, 2]\n");
    expectHas(m, spec + ":2: replicates vary preparation.seed");
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, 45]\n", {"plow.angle=10"});
    expectHas(m, "--set plow.angle=10: the spec sweeps plow.angle");
    m = refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, 45\n");
    expectHas(m, spec + ":3: malformed TOML");
    EXPECT_EQ(refusal(dir, "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, 45]\n"), "");
}

/// A sweep with a point that blows up: the other points finish, the failed one is recorded with its
/// reason, the exit code says so, and the table's numbers are the points' own summary.json.
TEST(Sweep, AFailingPointIsRecordedTheOthersFinishAndTheTableIsTheSummaries) {
    const auto dir = scratch("run");
    writeText(dir / "tiny.toml", tinyScene(3));
    writeText(dir / "spec.toml", "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, 60]\n"
                                 "[[points]]\nplow.angle = 45\nnumerics.dt_over_tau = 0.6\n");
    const std::string out = (dir / "out").string();
    const auto first = furrow("sweep '" + (dir / "spec.toml").string() + "' -o '" + out + "' -j 2 --allow-unstable", dir);
    EXPECT_EQ(first.code, 4) << first.err;
    EXPECT_NE(first.err.find("point angle=45_dt_over_tau=0.6 failed"), std::string::npos) << first.err;
    const auto failedReason = readText(dir / "out" / "status" / "angle=45_dt_over_tau=0.6.failed");
    EXPECT_NE(failedReason.find("blew up"), std::string::npos) << failedReason;

    const auto rows = readCsv(dir / "out" / "sweep.csv");
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_EQ(rows[0].at("point"), "angle=30");
    EXPECT_EQ(rows[0].at("plow.angle"), "30");
    EXPECT_EQ(rows[0].at("numerics.dt_over_tau"), "0.01");
    EXPECT_EQ(rows[2].at("status"), "failed");
    EXPECT_NE(rows[2].at("reason").find("blew up"), std::string::npos);
    EXPECT_EQ(rows[2].at("state_hash"), "");
    for (int i = 0; i < 2; ++i) {
        const auto& row = rows[i];
        EXPECT_EQ(row.at("status"), "done");
        const fs::path folder = dir / "out" / "points" / row.at("point");
        // An ordinary run folder with the point's scene.
        for (const char* file : {"scene.toml", "run.json", "timeseries.csv", "spectra.csv", "checkpoint.json", "summary.json"})
            EXPECT_TRUE(fs::exists(folder / file)) << folder / file;
        EXPECT_NE(readText(folder / "scene.toml").find(i == 0 ? "angle = 30" : "angle = 60"), std::string::npos);
        const std::string summary = readText(folder / "summary.json");
        for (const char* column : {"lift_force", "drag_force", "plowed_mass_area", "plowed_mass_momentum", "plowed_mass_geometric",
                                   "frictional_power", "injected_power"}) {
            EXPECT_EQ(row.at(column), summaryValue(summary, column, "mean")) << column;
            EXPECT_EQ(row.at(std::string(column) + "_error"), summaryValue(summary, column, "error")) << column;
        }
        EXPECT_EQ(row.at("effective_friction_area"), summaryValue(summary, "area"));
        EXPECT_EQ(row.at("frictional_fraction"), summaryValue(summary, "frictional_fraction"));
        EXPECT_EQ(row.at("spectra_lift_slope"), summaryValue(summary, "lift_slope"));
        EXPECT_EQ(row.at("wall_seconds"), summaryValue(summary, "wall_seconds"));
        EXPECT_EQ(row.at("state_hash"), summaryValue(summary, "state_hash"));
        EXPECT_EQ(row.at("state_hash").size(), 16u);
    }
    // Two points with the same bed-affecting settings shared one prepared bed.
    int sharedBeds = 0;
    for (const auto& entry : fs::directory_iterator(dir / "out" / "beds")) sharedBeds += entry.path().extension() == ".state";
    EXPECT_EQ(sharedBeds, 1);  // the blown-up point's bed (dt 0.6) was never saved
    const std::string json = readText(dir / "out" / "sweep.json");
    EXPECT_NE(json.find("\"plow.angle\": 30"), std::string::npos);
    EXPECT_NE(json.find("\"state_hash\": \"" + rows[0].at("state_hash") + "\""), std::string::npos);

    // The figures the points allow (an angle sweep: Fig. 7's two, Fig. 10, the spectra), as PNG of the
    // figure size with their data as CSV beside them; Fig. 10's points are the table's numbers.
    for (const char* figure : {"fig7_lift_vs_mass", "fig7_drag_vs_mass", "fig10_drag_vs_load", "fig4_spectra"}) {
        const fs::path png = dir / "out" / "figures" / (std::string(figure) + ".png");
        const std::string bytes = readText(png);
        ASSERT_GE(bytes.size(), 24u) << png;
        EXPECT_EQ(bytes.substr(1, 3), "PNG") << png;
        auto be32 = [&](size_t at) {
            return (static_cast<unsigned>(static_cast<unsigned char>(bytes[at])) << 24) | (static_cast<unsigned char>(bytes[at + 1]) << 16) |
                   (static_cast<unsigned char>(bytes[at + 2]) << 8) | static_cast<unsigned char>(bytes[at + 3]);
        };
        EXPECT_EQ(be32(16), 1280u) << png;  // IHDR width
        EXPECT_EQ(be32(20), 860u) << png;   // IHDR height
        EXPECT_TRUE(fs::exists(dir / "out" / "figures" / (std::string(figure) + ".csv"))) << figure;
    }
    const auto figure10 = readCsv(dir / "out" / "figures" / "fig10_drag_vs_load.csv");
    std::vector<double> plottedDrag, tableDrag;
    for (const auto& r : figure10)
        if (r.at("kind") == "point") plottedDrag.push_back(std::stod(r.at("y")));
    for (int i = 0; i < 2; ++i) tableDrag.push_back(std::stod(rows[i].at("drag_force")));
    ASSERT_EQ(plottedDrag.size(), 2u);
    std::sort(plottedDrag.begin(), plottedDrag.end()), std::sort(tableDrag.begin(), tableDrag.end());
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(plottedDrag[i], tableDrag[i], 1e-8 * std::fabs(tableDrag[i]));
    EXPECT_FALSE(fs::exists(dir / "out" / "figures" / "fig9_frictional_fraction.png"));  // mu was not swept

    // A rerun skips what is done and what failed; --collect rebuilds the same table.
    const std::string table = readText(dir / "out" / "sweep.csv");
    const auto again = furrow("sweep '" + (dir / "spec.toml").string() + "' -o '" + out + "' -j 2 --allow-unstable", dir);
    EXPECT_EQ(again.code, 4) << again.err;
    EXPECT_NE(again.err.find("2 done before, 1 failed before"), std::string::npos) << again.err;
    fs::remove(dir / "out" / "sweep.csv");
    const auto collected = furrow("sweep --collect '" + out + "'", dir);
    EXPECT_EQ(collected.code, 4) << collected.err;
    EXPECT_EQ(readText(dir / "out" / "sweep.csv"), table);

    // Another spec into the same folder is refused, and nothing is run.
    writeText(dir / "other.toml", "scene = \"tiny.toml\"\n[grid]\nplow.speed = [2, 3]\n");
    const auto other = furrow("sweep '" + (dir / "other.toml").string() + "' -o '" + out + "'", dir);
    EXPECT_EQ(other.code, 1);
    EXPECT_NE(other.err.find("holds a different sweep"), std::string::npos) << other.err;
    const auto otherSet = furrow("sweep '" + (dir / "spec.toml").string() + "' -o '" + out + "' --set run.total_time=2", dir);
    EXPECT_EQ(otherSet.code, 1);
    EXPECT_NE(otherSet.err.find("holds a different sweep"), std::string::npos) << otherSet.err;
    EXPECT_FALSE(fs::exists(dir / "out" / "points" / "speed=2"));
}

/// Every bundled spec parses against its base scene; each figure's spec comes in a reduced and a paper size,
/// and the paper-scale ones run the paper's bed (20 000 grains, L = 500 d).
TEST(SweepSpec, EveryBundledSpecParses) {
    const fs::path dir = fs::path(FURROW_SOURCE_DIR) / "assets" / "sweeps";
    int specs = 0;
    for (const auto& entry : fs::directory_iterator(dir)) {
        if (entry.path().extension() != ".toml") continue;
        ++specs;
        SCOPED_TRACE(entry.path().string());
        furrow::SweepPlan plan;
        ASSERT_NO_THROW(plan = furrow::loadSweepSpec(entry.path().string(), {}));
        EXPECT_FALSE(plan.points.empty());
        const std::string name = entry.path().stem().string();
        if (name.size() > 6 && name.substr(name.size() - 6) == "_paper") {
            const furrow::Scene scene = furrow::loadSceneFile(plan.baseScenePath, plan.baseOverrides);
            EXPECT_EQ(scene.params.grains.count, 20000);
            EXPECT_DOUBLE_EQ(scene.params.domain.length, 500.0);
        }
    }
    for (const char* figure : {"fig6", "fig7", "fig9", "fig10"})
        for (const char* size : {"_reduced", "_paper"})
            EXPECT_TRUE(fs::exists(dir / (std::string(figure) + size + ".toml"))) << figure << size;
    EXPECT_GE(specs, 8);
}

TEST(Sweep, SigintLosesNothingAndTheRerunEndsWithTheUninterruptedHashes) {
    const auto dir = scratch("sigint");
    writeText(dir / "tiny.toml", tinyScene(15));
    writeText(dir / "spec.toml", "scene = \"tiny.toml\"\n[grid]\nplow.angle = [30, 60]\n");
    const std::string spec = (dir / "spec.toml").string(), out = (dir / "out").string();
    const auto straight = furrow("sweep '" + spec + "' -o '" + (dir / "straight").string() + "' -j 1 -q", dir);
    ASSERT_EQ(straight.code, 0) << straight.err;

    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::execl(FURROW_BINARY, FURROW_BINARY, "sweep", spec.c_str(), "-o", out.c_str(), "-j", "1", "-q", static_cast<char*>(nullptr));
        std::_Exit(127);
    }
    // Interrupt once the first point is stepping (its first checkpoint is written after the bed).
    const fs::path firstCheckpoint = dir / "out" / "points" / "angle=30" / "checkpoint.json";
    for (int i = 0; i < 30000 && !fs::exists(firstCheckpoint); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    ::kill(pid, SIGINT);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    if (WEXITSTATUS(status) == 0) GTEST_SKIP() << "the sweep finished before the signal arrived";
    ASSERT_EQ(WEXITSTATUS(status), 130);
    EXPECT_FALSE(fs::exists(dir / "out" / "points" / "angle=60" / "summary.json"));
    auto rows = readCsv(dir / "out" / "sweep.csv");
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_TRUE(rows[0].at("status") == "unfinished" || rows[0].at("status") == "done") << rows[0].at("status");
    EXPECT_NE(rows[1].at("status"), "done");
    EXPECT_FALSE(fs::exists(dir / "out" / "status" / "angle=30.failed"));

    const auto resumed = furrow("sweep '" + spec + "' -o '" + out + "' -j 1", dir);
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    rows = readCsv(dir / "out" / "sweep.csv");
    const auto expected = readCsv(dir / "straight" / "sweep.csv");
    ASSERT_EQ(rows.size(), 2u);
    ASSERT_EQ(expected.size(), 2u);
    for (size_t i = 0; i < 2; ++i) {
        EXPECT_EQ(rows[i].at("status"), "done");
        EXPECT_EQ(rows[i].at("state_hash"), expected[i].at("state_hash")) << rows[i].at("point");
        EXPECT_EQ(rows[i].at("lift_force"), expected[i].at("lift_force"));
        EXPECT_TRUE(readText(dir / "out" / "points" / rows[i].at("point") / "timeseries.csv") ==
                    readText(dir / "straight" / "points" / rows[i].at("point") / "timeseries.csv"));
    }
    EXPECT_NE(readText(dir / "out" / "logs" / "angle=30.log").find("resuming"), std::string::npos);
}

}  // namespace
