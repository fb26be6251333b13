// furrow tests — `furrow accuracy`: the chart's files exist and parse (a scaled-down --quick run), the
// stability map's columns, and refusals for bad settings and options.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "process_support.h"

namespace {

namespace fs = std::filesystem;
using furrow::testing::furrow;
using furrow::testing::readText;

std::vector<std::string> splitCsvLine(const std::string& line) {
    std::vector<std::string> fields;
    std::string field;
    bool quoted = false;
    for (char c : line) {
        if (c == '"') quoted = !quoted;
        else if (c == ',' && !quoted) {
            fields.push_back(field);
            field.clear();
        } else field += c;
    }
    fields.push_back(field);
    return fields;
}

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        if (!line.empty()) out.push_back(line);
    return out;
}

bool isPng(const fs::path& path) {
    const std::string bytes = readText(path);
    return bytes.size() > 8 && bytes.compare(1, 3, "PNG") == 0;
}

/// `furrow accuracy FLAGS --scale 0.1 -q -o OUT` in the scratch folder NAME (OUT = its subfolder out):
/// the command's result, and the rows of OUT/CSV, whose first line (the header) must be `header`.
struct AccuracyRun {
    fs::path dir, out;
    furrow::testing::Result result;
    std::vector<std::string> csv;  ///< the CSV's lines, header first
};

AccuracyRun runAccuracyCommand(const std::string& name, const std::string& flags, const std::string& csvName, const std::string& header) {
    AccuracyRun run;
    run.dir = furrow::testing::scratch("accuracy", name);
    run.out = run.dir / "out";
    run.result = furrow("accuracy " + flags + " --scale 0.1 -q -o '" + run.out.string() + "'", run.dir);
    EXPECT_EQ(run.result.code, 0) << run.result.err;
    if (run.result.code != 0) return run;
    run.csv = lines(readText(run.out / csvName));
    EXPECT_FALSE(run.csv.empty());
    if (!run.csv.empty()) {
        EXPECT_EQ(run.csv[0], header);
    }
    return run;
}

// The quick chart at a tenth of its run lengths (a 150-grain plow): every file, the CSV's columns,
// every problem and metric for every setting, numbers that parse, the summary's lines.
TEST(Accuracy, QuickChartFilesExistAndParse) {
    const AccuracyRun run = runAccuracyCommand("quick", "--quick", "pareto.csv",
                                        "method,precision,dt_over_tau,tangential_model,skin,problem,error_metric,error,noise,"
                                        "wall_seconds_per_time_unit,particle_steps_per_second,activity,cpu_seconds_per_time_unit,sleep_speed");
    const auto& csv = run.csv;
    const fs::path &dir = run.dir, &out = run.out;
    ASSERT_GT(csv.size(), 20u);
    std::set<std::string> metrics, methods, precisions;
    std::map<std::string, int> adaptiveRows;  // "problem precision" -> rows with activity = adaptive
    std::map<std::string, std::set<double>> sleepSpeedsOf;  // precision -> the adaptive rows' sleep speeds
    std::map<std::string, double> errorOf;  // "method problem metric dt_over_tau" -> error (double kernel)
    std::map<std::string, double> floatErrorOf;  // "problem metric" -> error at the default setting in float
    int defaults = 0;
    for (size_t i = 1; i < csv.size(); ++i) {
        const auto f = splitCsvLine(csv[i]);
        ASSERT_EQ(f.size(), 14u) << csv[i];
        methods.insert(f[0]);
        precisions.insert(f[1]);
        metrics.insert(f[5] + "/" + f[6]);
        for (int k : {2, 4, 7, 8, 9, 10, 12}) {
            if (f[k] == "inf") continue;  // a run that blew up
            size_t used = 0;
            std::stod(f[k], &used);
            EXPECT_EQ(used, f[k].size()) << csv[i];
        }
        // Adaptive activity: the plow only, the default method and step, finite errors (the mound's grains
        // asleep against the all-active reference); a sleep speed only for it.
        ASSERT_TRUE(f[11] == "all" || f[11] == "adaptive") << csv[i];
        EXPECT_EQ(f[13].empty(), f[11] == "all") << csv[i];
        if (f[11] == "adaptive") {
            ++adaptiveRows[f[5] + " " + f[1]];
            sleepSpeedsOf[f[1]].insert(std::stod(f[13]));
            EXPECT_EQ(f[0] + " " + f[2] + " " + f[3], "velocity_verlet 0.01 regularized_coulomb") << csv[i];
            EXPECT_NE(f[7], "inf") << csv[i];
            continue;
        }
        const bool atDefault = f[0] == "velocity_verlet" && f[2] == "0.01" && f[3] == "regularized_coulomb" && f[4] == "0.15";
        if (f[1] == "float") {
            if (atDefault) floatErrorOf[f[5] + " " + f[6]] = std::stod(f[7]);
            continue;
        }
        if (atDefault) ++defaults;
        if (f[3] == "regularized_coulomb" && f[4] == "0.15") errorOf[f[0] + " " + f[5] + " " + f[6] + " " + f[2]] = std::stod(f[7]);
        if (f[5] == "two_disk_collision" && f[0] == "velocity_verlet" && f[2] == "0.01") {
            EXPECT_LT(std::stod(f[7]), 0.01) << "the default collision is within 1 % of the analytic one";
        }
    }
    EXPECT_EQ(methods, (std::set<std::string>{"velocity_verlet", "symplectic_euler", "gear"}));
    EXPECT_EQ(metrics, (std::set<std::string>{"two_disk_collision/restitution", "two_disk_collision/contact_time",
                                              "sliding_disk/final_speed", "sliding_disk/frictional_dissipation",
                                              "elastic_gas/energy_drift", "resting_column/overlap", "plow/drag", "plow/lift",
                                              "plow/plowed_mass"}));
    EXPECT_EQ(defaults, 9);  // the default setting has a row for every metric
    // Adaptive at the default sleep speed in either precision, and at half and twice it in double.
    EXPECT_EQ(adaptiveRows, (std::map<std::string, int>{{"plow double", 9}, {"plow float", 3}}));
    ASSERT_EQ(sleepSpeedsOf["double"].size(), 3u);
    ASSERT_EQ(sleepSpeedsOf["float"].size(), 1u);
    const double sleepSpeed = *sleepSpeedsOf["float"].begin();
    EXPECT_EQ(sleepSpeedsOf["double"], (std::set<double>{0.5 * sleepSpeed, sleepSpeed, 2 * sleepSpeed}));
    // The float pair kernel at the default setting: a row for every metric; on the collision within the
    // float tolerance of the double kernel's error (tests/test_precision.cpp); the sliding disk touches
    // only the wall (double in either precision): the same error; the resting column shows float's
    // rounding (above 1e-6 where double's is below 1e-9) yet stays below 1e-2.
    EXPECT_EQ(precisions, (std::set<std::string>{"double", "float"}));
    EXPECT_EQ(floatErrorOf.size(), 9u);
    for (const char* metric : {"two_disk_collision restitution", "two_disk_collision contact_time"})
        EXPECT_LT(floatErrorOf.at(metric), errorOf.at(std::string("velocity_verlet ") + metric + " 0.01") + 3e-5) << metric;
    EXPECT_EQ(floatErrorOf.at("sliding_disk final_speed"), errorOf.at("velocity_verlet sliding_disk final_speed 0.01"));
    EXPECT_LT(errorOf.at("velocity_verlet resting_column overlap 0.01"), 1e-9);
    EXPECT_GT(floatErrorOf.at("resting_column overlap"), 1e-6);
    EXPECT_LT(floatErrorOf.at("resting_column overlap"), 1e-2);
    // The observed order of convergence, log2 of the error ratio from dt/tau = 0.02 to 0.04: velocity
    // Verlet's restitution is second order (2 within 0.3), symplectic Euler's frictional dissipation of the
    // sliding disk first order (1 within 0.15). At smaller steps the restitution error is set by where the
    // first touch falls within a step, not by the order.
    auto order = [&](const std::string& method, const std::string& problemMetric) {
        const double coarse = errorOf.at(method + " " + problemMetric + " 0.04"), fine = errorOf.at(method + " " + problemMetric + " 0.02");
        return std::log2(coarse / fine);
    };
    EXPECT_NEAR(order("velocity_verlet", "two_disk_collision restitution"), 2.0, 0.3);
    EXPECT_NEAR(order("symplectic_euler", "sliding_disk frictional_dissipation"), 1.0, 0.15);
    EXPECT_TRUE(isPng(out / "pareto.png"));
    EXPECT_TRUE(isPng(out / "pareto_two_disk_collision_restitution.png"));
    EXPECT_TRUE(fs::exists(out / "mound.state"));
    const std::string summary = readText(out / "summary.txt");
    EXPECT_NE(summary.find("cheapest within 1 %"), std::string::npos) << summary;
    EXPECT_NE(summary.find("plow / drag"), std::string::npos) << summary;
    EXPECT_EQ(run.result.out, summary);
    EXPECT_NE(summary.find("default with adaptive activity: error"), std::string::npos) << summary;
    EXPECT_NE(summary.find("default with float and adaptive activity: error"), std::string::npos) << summary;

    // The folder exists now: refused without --force, with the reason.
    const auto again = furrow("accuracy --quick --scale 0.1 -q -o '" + out.string() + "'", dir);
    EXPECT_EQ(again.code, 1);
    EXPECT_NE(again.err.find("exists"), std::string::npos) << again.err;
}

TEST(Accuracy, StabilityMapColumns) {
    const AccuracyRun run = runAccuracyCommand("stability", "--stability --quick", "stability.csv",
                                        "method,precision,case,measured_critical_dt_over_tau,analytic_critical_dt_over_tau");
    const auto& csv = run.csv;
    const fs::path& out = run.out;
    ASSERT_GE(csv.size(), 10u);
    int resting = 0;
    std::map<std::string, std::map<std::string, std::pair<double, double>>> rowsOf;  // precision -> "method case" -> (measured, analytic)
    for (size_t i = 1; i < csv.size(); ++i) {
        const auto f = splitCsvLine(csv[i]);
        ASSERT_EQ(f.size(), 5u) << csv[i];
        const double measured = std::stod(f[3]);
        EXPECT_GT(measured, 0) << csv[i];
        rowsOf[f[1]][f[0] + " " + f[2]] = {measured, std::stod(f[4])};
        // A resting contact is the linear problem: velocity Verlet's bisection lands on its analytic limit
        // within 2 % (the test for an isolated pair; the map's grains weigh what a bed's do), with
        // the pair kernel in either precision.
        if (f[0] == "velocity_verlet" && f[2].find("resting") != std::string::npos) {
            EXPECT_NEAR(measured / std::stod(f[4]), 1.0, 0.02) << csv[i];
            ++resting;
        }
    }
    EXPECT_EQ(resting, 2);
    // Every integrator and case in both precisions. Float's rounding (the overlap to u (r_i + r_j) = 5e-8 d,
    // a force error ~4e-6 of a collision's peak, tests/test_precision.cpp) is far too small to move where a
    // run blows up: each float critical dt/tau lies within 2 % of double's (the quick map's last bisection
    // bracket is 0.25 / 2^5 = 0.8 % of it wide), and the flat wall's law is double in either precision, so
    // its rows are equal. The linear limit is the same for both.
    ASSERT_EQ(rowsOf.size(), 2u);
    ASSERT_EQ(rowsOf.at("double").size(), 12u);  // 3 integrators x 4 pair cases (no plow at this scale)
    ASSERT_EQ(rowsOf.at("float").size(), rowsOf.at("double").size());
    for (const auto& [key, value] : rowsOf.at("double")) {
        ASSERT_TRUE(rowsOf.at("float").count(key)) << key;
        const auto [measured, analytic] = rowsOf.at("float").at(key);
        EXPECT_EQ(analytic, value.second) << key;
        if (key.find("grain-wall") != std::string::npos) {
            EXPECT_EQ(measured, value.first) << key;
        } else {
            EXPECT_NEAR(measured / value.first, 1.0, 0.02) << key << ": float " << measured << ", double " << value.first;
        }
    }
    EXPECT_TRUE(isPng(out / "stability.png"));

    // The failure modes, a figure each, and what they show (from the text summary's lines): velocity
    // Verlet's resting contact decays just below its limit and grows just above it; symplectic Euler's
    // energy error on the elastic gas is many times velocity Verlet's; the pyramid falls under regularized
    // Coulomb friction and stands on the spring.
    for (const char* name : {"failure_verlet_limit", "failure_symplectic_euler", "failure_creep"}) {
        EXPECT_TRUE(isPng(out / (std::string(name) + ".png"))) << name;
        EXPECT_GE(lines(readText(out / (std::string(name) + ".csv"))).size(), 10u) << name;
    }
    const std::string summary = readText(out / "stability.txt");
    auto after = [&](const std::string& key, const std::string& marker) {
        const size_t line = summary.find(key);
        if (line == std::string::npos) return std::nan("");
        const size_t at = summary.find(marker, line);
        return at == std::string::npos ? std::nan("") : std::stod(summary.substr(at + marker.size()));
    };
    EXPECT_LT(after("at 0.95 of its limit", "energy x"), 1.0) << summary;
    EXPECT_GT(after("at 1.05 of its limit", "energy x"), 1e3) << summary;
    EXPECT_GT(after("symplectic_euler elastic gas", "K0 "), 10 * after("velocity_verlet elastic gas", "K0 ")) << summary;
    EXPECT_LT(after("regularized Coulomb pyramid", "y = "), 1.0) << summary;
    EXPECT_NEAR(after("spring pyramid", "y = "), 1.366, 1e-3) << summary;
}

// Bad settings: Gear with the spring model (no Gear path for the history), an unknown integrator.
TEST(Accuracy, BadIntegratorSettingsAreRefused) {
    const fs::path dir = furrow::testing::scratch("accuracy", "refusals");
    const std::string scene = std::string(FURROW_SOURCE_DIR) + "/assets/scenes/default.toml";
    auto gear = furrow("info '" + scene + "' --no-calibrate --set numerics.integrator='\"gear\"' --set material.tangential_model='\"spring\"'", dir);
    EXPECT_EQ(gear.code, 1);
    EXPECT_NE(gear.err.find("no path for the spring"), std::string::npos) << gear.err;
    auto unknown = furrow("info '" + scene + "' --no-calibrate --set numerics.integrator='\"rk4\"'", dir);
    EXPECT_EQ(unknown.code, 1);
    EXPECT_NE(unknown.err.find("numerics.integrator"), std::string::npos) << unknown.err;
    auto info = furrow("info '" + scene + "' --no-calibrate --set numerics.integrator='\"gear\"'", dir);
    EXPECT_EQ(info.code, 0) << info.err;
    EXPECT_NE(info.out.find("Gear predictor-corrector"), std::string::npos) << info.out;
    auto scale = furrow("accuracy --scale 2 -o '" + (dir / "x").string() + "'", dir);
    EXPECT_EQ(scale.code, 1);
    EXPECT_NE(scale.err.find("--scale"), std::string::npos) << scale.err;
}

}  // namespace
