// furrow — sweeps: the spec, the plan, shared beds, points as child processes, the table, Slurm.
#include "sweep.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <toml++/toml.h>

#include "bed.h"
#include "run_folder.h"
#include "bed_file.h"
#include "command.h"
#include "outputs.h"
#include "sweep_figures.h"

namespace furrow {

namespace fs = std::filesystem;

namespace {

// ---- small helpers ---------------------------------------------------------------------------

// fnv1a: the run folder's (run_folder.h), so one hash names beds, plans and checkpoints.

std::string hex16(std::uint64_t value) {
    char buffer[17];
    std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(value));
    return buffer;
}

std::string readText(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

std::string firstLine(const std::string& text) {
    const auto end = text.find('\n');
    return end == std::string::npos ? text : text.substr(0, end);
}

std::string jsonQuote(const std::string& text) {
    std::string out = "\"";
    for (char c : text) {
        if (c == '"' || c == '\\') out += '\\', out += c;
        else if (c == '\n') out += "\\n";
        else if (static_cast<unsigned char>(c) < 0x20) out += ' ';
        else out += c;
    }
    return out + "\"";
}

std::string csvCell(const std::string& text) {
    if (text.find_first_of(",\"\n") == std::string::npos) return text;
    std::string out = "\"";
    for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
    return out + "\"";
}

std::string shellQuote(const std::string& text) {
    std::string out = "'";
    for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

/// The shortest decimal text that reads back as the same double.
std::string shortestNumber(double value) {
    char buffer[40];
    if (value == std::nearbyint(value) && std::fabs(value) < 1e15) {
        std::snprintf(buffer, sizeof buffer, "%.0f", value);  // 30, not 3e+01
        return buffer;
    }
    for (int precision = 1; precision <= 17; ++precision) {
        std::snprintf(buffer, sizeof buffer, "%.*g", precision, value);
        if (std::strtod(buffer, nullptr) == value) break;
    }
    return buffer;
}

/// A TOML scalar as the VALUE of a --set KEY=VALUE (floats keep a decimal point).
std::string overrideText(const toml::node& node) {
    if (auto v = node.as_integer()) return std::to_string(v->get());
    if (auto v = node.as_floating_point()) {
        const double x = v->get();
        if (std::isnan(x)) return "nan";
        if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
        std::string text = shortestNumber(x);
        if (text.find_first_of(".en") == std::string::npos) text += ".0";
        return text;
    }
    if (auto v = node.as_boolean()) return v->get() ? "true" : "false";
    if (auto v = node.as_string()) {
        std::string out = "\"";
        for (char c : v->get()) {
            if (c == '"' || c == '\\') out += '\\';
            out += c;
        }
        return out + "\"";
    }
    return "";
}

/// How a value reads in a point's name and the table (strings without quotes, numbers shortest).
std::string displayText(const toml::node& node) {
    if (auto v = node.as_string()) return v->get();
    if (auto v = node.as_floating_point()) return shortestNumber(v->get());
    return overrideText(node);
}

/// Keys of a (nested) TOML table as dotted names with their nodes, in file order.
void flatten(const toml::table& table, const std::string& prefix, std::vector<std::pair<std::string, const toml::node*>>& out) {
    for (auto&& [key, node] : table) {
        const std::string dotted = prefix + std::string(key.str());
        if (const auto* sub = node.as_table()) flatten(*sub, dotted + ".", out);
        else out.emplace_back(dotted, &node);
    }
}

int lineOf(const toml::node& node) { return static_cast<int>(node.source().begin.line); }

[[noreturn]] void refuseSpec(const std::string& spec, int line, const std::string& message) {
    throw SceneFileError(spec + (line > 0 ? ":" + std::to_string(line) : "") + ": " + message);
}

std::string nearestWord(const std::string& word, const std::vector<std::string>& candidates) {
    std::string best;
    int bestDistance = 1 << 30;
    for (const auto& c : candidates)
        if (const int d = editDistance(word, c); d < bestDistance) bestDistance = d, best = c;
    return best;
}

/// What decides a prepared bed: the scene without the plow, the run protocol, the outputs and the
/// thread count (results do not depend on it), plus the time step the bed is settled with.
std::string bedKey(const Scene& scene) {
    toml::table root = toml::parse(sceneToToml(scene));
    for (const char* section : {"name", "plow", "run", "fields", "bed"}) root.erase(section);
    if (auto* numerics = root["numerics"].as_table()) numerics->erase("threads");
    std::ostringstream text;
    text << toml::toml_formatter{root};
    try {
        char dt[40];
        std::snprintf(dt, sizeof dt, "%a", makeModel(scene.params).timeStep);
        text << "\n# time step " << dt;
    } catch (const ParameterError&) {
        // A point the engine refuses fails when it runs; its bed key needs no time step.
    }
    return text.str();
}

/// The parts of a plan that must match for a rerun into the same folder (not where the spec lies).
std::string planFingerprint(const SweepPlan& plan) {
    std::string text;
    for (const auto& key : plan.keys) text += "key " + key + "\n";
    for (const auto& p : plan.points) {
        text += "point " + p.name + " " + p.sceneHash + " " + p.bed;
        for (const auto& o : p.overrides) text += " " + o;
        text += "\n";
    }
    return text;
}

}  // namespace

// ---- the spec --------------------------------------------------------------------------------

SweepPlan loadSweepSpec(const std::string& specPath, const std::vector<std::string>& commandLineOverrides) {
    std::ifstream in(specPath, std::ios::binary);
    if (!in) throw SceneFileError(specPath + ": cannot open sweep spec");
    std::ostringstream specText;
    specText << in.rdbuf();
    toml::table root;
    try {
        root = toml::parse(specText.str(), specPath);
    } catch (const toml::parse_error& error) {
        refuseSpec(specPath, static_cast<int>(error.source().begin.line), "malformed TOML: " + std::string(error.description()));
    }
    const std::vector<std::string> specKeys = {"scene", "description", "replicates", "set", "grid", "points"};
    for (auto&& [key, node] : root) {
        const std::string k(key.str());
        if (std::find(specKeys.begin(), specKeys.end(), k) == specKeys.end())
            refuseSpec(specPath, static_cast<int>(key.source().begin.line),
                       "unknown key " + k + "; did you mean " + nearestWord(k, specKeys) + "? (a sweep spec has " +
                           "scene, description, replicates, [set], [grid], [[points]])");
    }

    SweepPlan plan;
    plan.specPath = fs::absolute(specPath).lexically_normal().string();
    const auto* sceneNode = root.get("scene");
    if (!sceneNode) refuseSpec(specPath, 0, "no scene = \"BASE.toml\" (the base scene, relative to the spec)");
    if (!sceneNode->is_string()) refuseSpec(specPath, lineOf(*sceneNode), "scene must be a string (a path relative to the spec)");
    fs::path base = sceneNode->as_string()->get();
    if (base.is_relative()) base = fs::path(plan.specPath).parent_path() / base;
    plan.baseScenePath = base.lexically_normal().string();
    if (!fs::is_regular_file(plan.baseScenePath))
        refuseSpec(specPath, lineOf(*sceneNode), "scene = \"" + sceneNode->as_string()->get() + "\": no such file " + plan.baseScenePath);
    const std::string baseText = readText(plan.baseScenePath);
    const std::string baseDir = fs::path(plan.baseScenePath).parent_path().string();

    // Parses the base scene with these overrides; an error from the last one is reported at its line
    // in the spec (the scene parser's message, with the nearest key for an unknown one).
    auto parseWith = [&](const std::vector<std::string>& overrides, const std::string& where, int line) {
        try {
            return parseScene(baseText, plan.baseScenePath, baseDir, overrides);
        } catch (const SceneFileError& error) {
            std::string message = error.what();
            if (!overrides.empty()) {
                const std::string prefix = plan.baseScenePath + ": --set " + overrides.back() + ": ";
                if (message.rfind(prefix, 0) == 0) message = message.substr(prefix.size());
            }
            if (where.empty()) throw;
            refuseSpec(specPath, line, where + ": " + message);
        }
    };

    // [set], then the command line's --set: the base scene of every point.
    if (const auto* setNode = root.get("set")) {
        if (!setNode->is_table()) refuseSpec(specPath, lineOf(*setNode), "set must be a table ([set] with KEY = VALUE lines)");
        std::vector<std::pair<std::string, const toml::node*>> entries;
        flatten(*setNode->as_table(), "", entries);
        for (const auto& [key, node] : entries) {
            if (node->is_array()) refuseSpec(specPath, lineOf(*node), "set." + key + ": one value, not an array (sweep it in [grid])");
            plan.baseOverrides.push_back(key + "=" + overrideText(*node));
            parseWith(plan.baseOverrides, "set." + key, lineOf(*node));
        }
    }
    for (const auto& o : commandLineOverrides) {
        plan.baseOverrides.push_back(o);
        parseWith(plan.baseOverrides, "", 0);  // a bad --set is reported as --set reports it
    }
    const Scene baseScene = parseWith(plan.baseOverrides, "", 0);

    // A value of a swept key, checked against the base scene as --set checks it.
    auto checkValue = [&](const std::string& key, const toml::node& node, const std::string& where) {
        if (node.is_array() || node.is_table()) refuseSpec(specPath, lineOf(node), where + ": must be a single value");
        auto overrides = plan.baseOverrides;
        overrides.push_back(key + "=" + overrideText(node));
        parseWith(overrides, where, lineOf(node));
    };
    auto addKey = [&](const std::string& key) {
        if (std::find(plan.keys.begin(), plan.keys.end(), key) == plan.keys.end()) plan.keys.push_back(key);
    };

    // [grid]: every combination, the first key varying slowest.
    std::vector<std::pair<std::string, std::vector<const toml::node*>>> grid;
    if (const auto* gridNode = root.get("grid")) {
        if (!gridNode->is_table()) refuseSpec(specPath, lineOf(*gridNode), "grid must be a table ([grid] with KEY = [values])");
        std::vector<std::pair<std::string, const toml::node*>> entries;
        flatten(*gridNode->as_table(), "", entries);
        for (const auto& [key, node] : entries) {
            const auto* array = node->as_array();
            if (!array || array->empty())
                refuseSpec(specPath, lineOf(*node), "grid." + key + ": must be a non-empty array of values, e.g. [15, 30, 45]");
            std::vector<const toml::node*> values;
            std::set<std::string> seen;
            for (const auto& value : *array) {
                checkValue(key, value, "grid." + key);
                if (!seen.insert(overrideText(value)).second)
                    refuseSpec(specPath, lineOf(value), "grid." + key + ": the value " + displayText(value) + " is listed twice");
                values.push_back(&value);
            }
            grid.emplace_back(key, values);
            addKey(key);
        }
    }
    // [[points]]: explicit points, each a table of KEY = VALUE.
    std::vector<std::vector<std::pair<std::string, const toml::node*>>> explicitPoints;
    if (const auto* pointsNode = root.get("points")) {
        const auto* array = pointsNode->as_array();
        if (!array || !array->is_array_of_tables())
            refuseSpec(specPath, lineOf(*pointsNode), "points must be an array of tables ([[points]] with KEY = VALUE lines)");
        for (size_t i = 0; i < array->size(); ++i) {
            std::vector<std::pair<std::string, const toml::node*>> entries;
            flatten(*array->get(i)->as_table(), "", entries);
            for (const auto& [key, node] : entries) {
                checkValue(key, *node, "points[" + std::to_string(i) + "]." + key);
                addKey(key);
            }
            explicitPoints.push_back(entries);
        }
    }
    if (grid.empty() && explicitPoints.empty())
        refuseSpec(specPath, 0, "no points: give a [grid] of KEY = [values] and/or [[points]] with KEY = VALUE");

    int replicates = 1;
    if (const auto* node = root.get("replicates")) {
        const auto* value = node->as_integer();
        if (!value || value->get() < 1 || value->get() > 10000)
            refuseSpec(specPath, lineOf(*node), "replicates must be an integer from 1 (one bed seed per point) to 10000");
        replicates = static_cast<int>(value->get());
        if (replicates > 1 && std::find(plan.keys.begin(), plan.keys.end(), "preparation.seed") != plan.keys.end())
            refuseSpec(specPath, lineOf(*node), "replicates vary preparation.seed, which the spec already sweeps: give one of them");
        if (replicates > 1) addKey("preparation.seed");
    }
    for (const auto& o : commandLineOverrides) {
        const std::string key = o.substr(0, o.find('='));
        if (std::find(plan.keys.begin(), plan.keys.end(), key) != plan.keys.end())
            throw SceneFileError(specPath + ": --set " + o + ": the spec sweeps " + key + "; --set changes only the base scene");
    }

    // Short names for the folder names: the last part of the key, unless two keys share it.
    std::map<std::string, std::string> shortName;
    for (const auto& key : plan.keys) {
        const std::string last = key.substr(key.find_last_of('.') + 1);
        const bool shared = std::count_if(plan.keys.begin(), plan.keys.end(), [&](const std::string& other) {
                                return other.substr(other.find_last_of('.') + 1) == last;
                            }) > 1;
        shortName[key] = shared ? key : (key == "preparation.seed" ? "seed" : last);
    }
    struct Raw {
        std::vector<std::string> overrides;
        std::vector<std::pair<std::string, std::string>> parts;  // key, name part
    };
    std::vector<Raw> raws;
    auto part = [&](const std::string& key, const toml::node& value) {
        std::string text = shortName[key] + "=" + displayText(value);
        for (char& c : text)
            if (c == '/' || c == ' ' || c == '\\' || static_cast<unsigned char>(c) < 0x20) c = '-';
        return text;
    };
    if (!grid.empty()) {
        std::vector<size_t> at(grid.size(), 0);
        for (;;) {
            Raw raw;
            for (size_t k = 0; k < grid.size(); ++k) {
                raw.overrides.push_back(grid[k].first + "=" + overrideText(*grid[k].second[at[k]]));
                raw.parts.emplace_back(grid[k].first, part(grid[k].first, *grid[k].second[at[k]]));
            }
            raws.push_back(raw);
            size_t k = grid.size();
            while (k > 0 && ++at[k - 1] == grid[k - 1].second.size()) at[--k] = 0;
            if (k == 0) break;
        }
    }
    for (const auto& entries : explicitPoints) {
        Raw raw;
        for (const auto& [key, node] : entries) {
            raw.overrides.push_back(key + "=" + overrideText(*node));
            raw.parts.emplace_back(key, part(key, *node));
        }
        raws.push_back(raw);
    }
    const std::uint64_t firstSeed = baseScene.params.preparation.seed;
    std::map<std::string, size_t> byName, byScene;
    for (const auto& raw : raws)
        for (int r = 0; r < replicates; ++r) {
            SweepPoint point;
            point.overrides = raw.overrides;
            auto parts = raw.parts;
            if (replicates > 1) {
                const std::string seed = std::to_string(firstSeed + static_cast<std::uint64_t>(r));
                point.overrides.push_back("preparation.seed=" + seed);
                parts.emplace_back("preparation.seed", "seed=" + seed);
            }
            // The name lists the point's keys in the spec's key order: angle=30_speed=4.
            for (const auto& key : plan.keys)
                for (const auto& [partKey, text] : parts)
                    if (partKey == key) point.name += (point.name.empty() ? "" : "_") + text;
            if (point.name.empty()) point.name = "base";
            auto overrides = plan.baseOverrides;
            overrides.insert(overrides.end(), point.overrides.begin(), point.overrides.end());
            Scene scene;
            try {
                scene = parseScene(baseText, plan.baseScenePath, baseDir, overrides);
            } catch (const SceneFileError& error) {
                refuseSpec(specPath, 0, "point " + point.name + ": " + error.what());
            }
            const std::string sceneText = sceneToToml(scene);
            point.sceneHash = hex16(fnv1a(sceneText));
            const toml::table resolved = toml::parse(sceneText);
            for (const auto& key : plan.keys) {
                const auto value = resolved.at_path(key);
                point.values.push_back(value ? displayText(*value.node()) : std::string());
            }
            if (scene.run.bedFile.empty() && scene.params.grains.explicitGrains.empty())
                point.bed = "bed_" + hex16(fnv1a(bedKey(scene))) + ".state";
            const size_t index = plan.points.size();
            if (auto [it, fresh] = byName.emplace(point.name, index); !fresh)
                refuseSpec(specPath, 0, "points " + std::to_string(it->second) + " and " + std::to_string(index) + " are both named " +
                                            point.name + " (list each point once)");
            if (auto [it, fresh] = byScene.emplace(point.sceneHash, index); !fresh)
                refuseSpec(specPath, 0, "point " + point.name + " runs the same scene as point " +
                                            plan.points[it->second].name + " (list each point once)");
            plan.points.push_back(point);
        }
    return plan;
}

// ---- the plan in OUT -------------------------------------------------------------------------

std::string sweepPlanToToml(const SweepPlan& plan) {
    auto array = [](const std::vector<std::string>& items) {
        toml::array a;
        for (const auto& s : items) a.push_back(s);
        return a;
    };
    toml::table root{{"spec", plan.specPath},
                     {"base_scene", plan.baseScenePath},
                     {"base_set", array(plan.baseOverrides)},
                     {"keys", array(plan.keys)}};
    toml::array points;
    for (const auto& p : plan.points)
        points.push_back(toml::table{{"name", p.name},
                                     {"set", array(p.overrides)},
                                     {"values", array(p.values)},
                                     {"scene_hash", p.sceneHash},
                                     {"bed", p.bed}});
    root.insert("point", std::move(points));
    std::ostringstream out;
    out << "# furrow sweep plan (written by furrow sweep; --point and --collect read it). Do not edit.\n";
    out << toml::toml_formatter{root} << "\n";
    return out.str();
}

SweepPlan readSweepPlan(const std::string& outDir) {
    const fs::path path = fs::path(outDir) / "sweep_plan.toml";
    if (!fs::exists(path)) throw CommandError(exitcode::badInput, outDir + ": not a sweep folder (no sweep_plan.toml)");
    toml::table root;
    try {
        root = toml::parse_file(path.string());
    } catch (const toml::parse_error& error) {
        throw CommandError(exitcode::ioFailure, path.string() + ": " + std::string(error.description()));
    }
    auto strings = [](const toml::node_view<const toml::node>& node) {
        std::vector<std::string> out;
        if (const auto* a = node.as_array())
            for (const auto& item : *a) out.push_back(item.value_or(std::string()));
        return out;
    };
    const toml::table& r = root;
    SweepPlan plan;
    plan.specPath = r["spec"].value_or(std::string());
    plan.baseScenePath = r["base_scene"].value_or(std::string());
    plan.baseOverrides = strings(r["base_set"]);
    plan.keys = strings(r["keys"]);
    if (const auto* points = r["point"].as_array())
        for (const auto& node : *points) {
            const toml::node_view<const toml::node> p{&node};
            SweepPoint point;
            point.name = p["name"].value_or(std::string());
            point.overrides = strings(p["set"]);
            point.values = strings(p["values"]);
            point.sceneHash = p["scene_hash"].value_or(std::string());
            point.bed = p["bed"].value_or(std::string());
            plan.points.push_back(point);
        }
    return plan;
}

Scene sweepPointScene(const SweepPlan& plan, size_t index, const std::string& outDir) {
    const auto& point = plan.points.at(index);
    auto overrides = plan.baseOverrides;
    overrides.insert(overrides.end(), point.overrides.begin(), point.overrides.end());
    Scene scene = loadSceneFile(plan.baseScenePath, overrides);
    if (hex16(fnv1a(sceneToToml(scene))) != point.sceneHash)
        throw CommandError(exitcode::badInput, "point " + point.name + ": the scene differs from the sweep's plan (" +
                                                   plan.baseScenePath + " changed since the sweep began?)");
    if (!point.bed.empty()) {
        overrides.push_back("bed.file=" + overrideText(toml::value<std::string>(
                                              (fs::absolute(outDir) / "beds" / point.bed).lexically_normal().string())));
        scene = loadSceneFile(plan.baseScenePath, overrides);
    }
    return scene;
}

namespace {

/// Writes OUT/sweep_plan.toml, or checks that the one there is this sweep's.
void checkOrWritePlan(const SweepPlan& plan, const fs::path& out) {
    const fs::path path = out / "sweep_plan.toml";
    if (fs::exists(path)) {
        const SweepPlan stored = readSweepPlan(out.string());
        if (planFingerprint(stored) != planFingerprint(plan)) {
            auto list = [](const std::vector<std::string>& keys) {
                std::string text;
                for (const auto& k : keys) text += (text.empty() ? "" : ", ") + k;
                return text;
            };
            std::string why = stored.keys != plan.keys ? "it sweeps " + list(stored.keys) + "; this spec " + list(plan.keys) : "";
            if (why.empty() && stored.points.size() != plan.points.size())
                why = "it has " + std::to_string(stored.points.size()) + " points, this spec " + std::to_string(plan.points.size());
            for (size_t i = 0; why.empty() && i < plan.points.size(); ++i)
                if (stored.points[i].name != plan.points[i].name || stored.points[i].sceneHash != plan.points[i].sceneHash)
                    why = "its point " + std::to_string(i) + " (" + stored.points[i].name + ") is another scene than " + plan.points[i].name;
            throw CommandError(exitcode::badInput, out.string() + " holds a different sweep (" + why + ", from " + stored.specPath +
                                                       "); give another -o, or remove " + out.string());
        }
        return;
    }
    std::error_code ec;
    if (fs::exists(out) && !fs::is_empty(out, ec))
        throw CommandError(exitcode::badInput, out.string() + " exists and is not a sweep folder (no sweep_plan.toml)");
    try {
        fs::create_directories(out);
        writeFileAtomic(path.string(), sweepPlanToToml(plan));
    } catch (const std::exception& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
}

void makeFolders(const fs::path& out) {
    try {
        for (const char* sub : {"points", "beds", "status", "logs"}) fs::create_directories(out / sub);
    } catch (const std::exception& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
}

/// An exclusive flock on a file (created), released when the object goes.
class FileLock {
public:
    explicit FileLock(const fs::path& path) : fd_(::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644)) {
        if (fd_ < 0) throw CommandError(exitcode::ioFailure, path.string() + ": cannot open: " + std::strerror(errno));
    }
    ~FileLock() { ::close(fd_); }
    FileLock(const FileLock&) = delete;
    FileLock& operator=(const FileLock&) = delete;
    /// Waits for the lock (or a stop request); false if stopped.
    bool wait(const volatile std::sig_atomic_t* stop) {
        for (;;) {
            if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) return true;
            if (stop && *stop) return false;
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
    }
    bool tryLock() { return ::flock(fd_, LOCK_EX | LOCK_NB) == 0; }

private:
    int fd_;
};

/// unfinished: a checkpoint and no summary.json (interrupted, or running now).
enum class PointStatus { pending, unfinished, done, failed };

const char* statusName(PointStatus s) {
    switch (s) {
        case PointStatus::done: return "done";
        case PointStatus::failed: return "failed";
        case PointStatus::unfinished: return "unfinished";
        default: return "pending";
    }
}

PointStatus pointStatus(const fs::path& out, const SweepPoint& point) {
    const fs::path folder = out / "points" / point.name;
    if (fs::exists(folder / "summary.json")) return PointStatus::done;
    if (fs::exists(out / "status" / (point.name + ".failed"))) return PointStatus::failed;
    if (hasCheckpoint(folder)) return PointStatus::unfinished;
    return PointStatus::pending;
}

/// Prepares the point's shared bed if no other process has (one preparer at a time, flock).
void ensureBed(const Scene& scene, const fs::path& bedPath, const SweepOptions& options, int threads) {
    if (fs::exists(bedPath)) return;
    const fs::path failed = fs::path(bedPath.string() + ".failed");
    auto refuseFailed = [&] {
        throw CommandError(exitcode::blowUp, "the shared bed " + bedPath.filename().string() + " could not be prepared: " +
                                                 firstLine(readText(failed)));
    };
    if (fs::exists(failed)) refuseFailed();
    FileLock lock(bedPath.string() + ".lock");
    if (!lock.wait(options.stopRequested)) throw CommandError(exitcode::interrupted, "interrupted waiting for the shared bed");
    if (fs::exists(bedPath)) return;  // prepared by another point meanwhile
    if (fs::exists(failed)) refuseFailed();
    Scene bedScene = scene;
    bedScene.run.bedFile.clear();
    writeFileAtomic(bedPath.string().substr(0, bedPath.string().size() - 6) + ".toml", sceneToToml(bedScene));
    try {
        prepareBedFile(bedScene, bedPath.string(), false, options.quiet, options.allowUnstable, threads, options.stopRequested);
    } catch (const CommandError& error) {
        if (error.code != exitcode::interrupted) writeFileAtomic(failed.string(), "exit " + std::to_string(error.code) + ": " + error.what() + "\n");
        throw CommandError(error.code, "preparing the shared bed " + bedPath.filename().string() + ": " + error.what());
    }
}

/// Runs (or resumes, or skips) one point in this process. Returns its exit code.
int runPoint(const SweepPlan& plan, size_t index, const SweepOptions& options) {
    const fs::path out(options.outDir);
    const auto& point = plan.points.at(index);
    const fs::path folder = out / "points" / point.name;
    const fs::path failedFile = out / "status" / (point.name + ".failed");
    auto say = [&](const std::string& text) {
        if (!options.quiet) std::fprintf(stderr, "furrow: point %zu %s: %s\n", index, point.name.c_str(), text.c_str());
    };
    if (fs::exists(folder / "summary.json")) {
        say("already done");
        return exitcode::success;
    }
    if (fs::exists(failedFile)) {
        if (!options.retryFailed) {
            std::fprintf(stderr, "furrow: point %s failed before (%s); --retry-failed runs it again\n", point.name.c_str(),
                         firstLine(readText(failedFile)).c_str());
            return exitcode::pointsFailed;
        }
        fs::remove_all(folder);
        fs::remove(failedFile);
        if (!point.bed.empty()) fs::remove(out / "beds" / (point.bed + ".failed"));
    }
    const int threads = options.threads;
    try {
        Scene scene = sweepPointScene(plan, index, out.string());
        if (!point.bed.empty()) ensureBed(scene, out / "beds" / point.bed, options, threads);
        RunOptions run;
        run.outDir = folder.string();
        run.quiet = options.quiet;
        run.allowUnstable = options.allowUnstable;
        run.threads = threads;
        run.stopRequested = options.stopRequested;
        if (hasCheckpoint(folder) && fs::exists(folder / "run.json")) {
            run.resume = true;
            scene = resumeScene(folder.string());
        } else if (fs::exists(folder)) {
            run.force = true;  // started but never checkpointed: start again
        }
        const RunResult result = runScene(scene, run);
        say("done, state hash " + hex16(result.stateHash));
        return exitcode::success;
    } catch (const CommandError& error) {
        if (error.code == exitcode::interrupted) {
            say(error.what());
            return exitcode::interrupted;
        }
        writeFileAtomic(failedFile.string(), "exit " + std::to_string(error.code) + ": " + error.what() + "\n");
        std::fprintf(stderr, "furrow: point %s failed: %s\n", point.name.c_str(), error.what());
        return error.code;
    } catch (const SceneFileError& error) {
        writeFileAtomic(failedFile.string(), "exit 1: " + std::string(error.what()) + "\n");
        std::fprintf(stderr, "furrow: point %s failed: %s\n", point.name.c_str(), error.what());
        return exitcode::badInput;
    }
}

// ---- summary.json, read as flat leaves ---------------------------------------------------------

struct JsonLeaf {
    std::vector<std::string> path;
    std::string text;  ///< the number, true/false/null as written, or the string's characters
    bool isString = false;
};

/// A small JSON reader for summary.json: every scalar with its path (arrays index as "0", "1", ...).
class JsonLeaves {
public:
    JsonLeaves(const std::string& text, const std::string& name) : s_(text), name_(name) {
        std::vector<std::string> path;
        value(path);
        space();
        if (i_ != s_.size()) fail("trailing text");
    }
    std::vector<JsonLeaf> leaves;

private:
    const std::string& s_;
    std::string name_;
    size_t i_ = 0;

    [[noreturn]] void fail(const std::string& why) const {
        throw CommandError(exitcode::ioFailure, name_ + ": not JSON at character " + std::to_string(i_) + " (" + why + ")");
    }
    void space() {
        while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    std::string string() {
        if (s_[i_] != '"') fail("expected a string");
        std::string out;
        for (++i_; i_ < s_.size() && s_[i_] != '"'; ++i_) {
            if (s_[i_] == '\\' && i_ + 1 < s_.size()) {
                const char c = s_[++i_];
                if (c == 'n') out += '\n';
                else if (c == 't') out += '\t';
                else if (c == 'u') out += '?', i_ += 4;
                else out += c;
            } else {
                out += s_[i_];
            }
        }
        if (i_ >= s_.size()) fail("unterminated string");
        ++i_;
        return out;
    }
    void value(std::vector<std::string>& path) {
        space();
        if (i_ >= s_.size()) fail("unexpected end");
        const char c = s_[i_];
        if (c == '{' || c == '[') {
            ++i_;
            const char close = c == '{' ? '}' : ']';
            space();
            if (i_ < s_.size() && s_[i_] == close) return void(++i_);
            for (int k = 0;; ++k) {
                space();
                if (c == '{') {
                    path.push_back(string());
                    space();
                    if (i_ >= s_.size() || s_[i_] != ':') fail("expected ':'");
                    ++i_;
                } else {
                    path.push_back(std::to_string(k));
                }
                value(path);
                path.pop_back();
                space();
                if (i_ < s_.size() && s_[i_] == ',') {
                    ++i_;
                    continue;
                }
                if (i_ < s_.size() && s_[i_] == close) return void(++i_);
                fail("expected ',' or a closing bracket");
            }
        }
        JsonLeaf leaf;
        leaf.path = path;
        if (c == '"') {
            leaf.text = string();
            leaf.isString = true;
        } else {
            const size_t start = i_;
            while (i_ < s_.size() && std::string(",}] \t\r\n").find(s_[i_]) == std::string::npos) ++i_;
            leaf.text = s_.substr(start, i_ - start);
            if (leaf.text.empty()) fail("expected a value");
        }
        leaves.push_back(leaf);
    }
};

/// The table's column for a summary.json leaf, or "" for leaves the table leaves out (the scene, the
/// fields grid, the block counts). Steady-state means keep their timeseries names (lift_force,
/// lift_force_error); other groups are prefixed with the group (power_balance_injected, ...).
std::string columnFor(const std::vector<std::string>& path) {
    auto join = [&](size_t from) {
        std::string name;
        for (size_t k = from; k < path.size(); ++k) name += (name.empty() ? "" : "_") + path[k];
        return name;
    };
    if (path.empty()) return "";
    const std::string& group = path[0];
    if (path.size() == 1) {
        static const std::set<std::string> top = {"state_hash", "wall_seconds", "final_step", "final_time", "samples", "furrow_commit"};
        return top.count(group) ? group : "";
    }
    if (group == "steady_state") {
        if (path[1] == "means" && path.size() >= 3) {
            if (path.size() == 3) return path[2];
            if (path.size() == 4 && path[3] == "mean") return path[2];
            if (path.size() == 4 && path[3] == "error") return path[2] + "_error";
            return "";
        }
        if (path.size() == 2) return "steady_" + path[1];
        if (path.back().rfind("frictional_fraction", 0) == 0) return path.back();  // and frictional_fraction_error
        std::string name = join(1);
        if (path.back() == "mean") name = name.substr(0, name.size() - 5);
        return name;
    }
    if (group == "spectra" || group == "energy_balance") return join(0);
    // The washboard's scalars (surface.csv's analysis; the per-lap lists stay in each point's summary).
    if (group == "ripples" && path.size() == 2) {
        static const std::set<std::string> scalars = {"laps", "growth_rate_per_lap", "growth_rate_per_lap_error", "growth_rate",
                                                      "growth_r_squared", "final_amplitude", "final_wavelength", "initial_amplitude",
                                                      "drift_per_lap", "drift_per_lap_error", "drift_speed", "drift_speed_error",
                                                      "drift_correlation_mean", "drift_pairs"};
        return scalars.count(path[1]) ? "ripples_" + path[1] : "";
    }
    if (group == "oscillation" && path.size() == 2 && path[1] != "method") return "oscillation_" + path[1];
    // The shear band under the mound (fields.shear_band): its width and slope per point.
    if (group == "fields" && path.size() == 3 && path[1] == "shear_band" && path[2] != "csv") return "shear_band_" + path[2];
    return "";
}

struct TableCounts {
    int done = 0, failed = 0, unfinished = 0, pending = 0;
};

/// Writes OUT/sweep.csv and OUT/sweep.json from the points' folders; returns the counts.
TableCounts writeTable(const SweepPlan& plan, const fs::path& out) {
    struct Row {
        PointStatus status;
        std::string reason;
        std::map<std::string, std::pair<std::string, bool>> cells;  // column -> (text, is a string)
        double gravity = 1, polydispersity = 0.2;                   // the point's scene, for the figures
    };
    std::vector<Row> rows;
    std::vector<std::string> grouped, top;
    std::set<std::string> known;
    TableCounts counts;
    for (const auto& point : plan.points) {
        Row row;
        row.status = pointStatus(out, point);
        const fs::path folder = out / "points" / point.name;
        if (row.status == PointStatus::failed) row.reason = firstLine(readText(out / "status" / (point.name + ".failed")));
        if (row.status == PointStatus::done) {
            const std::string text = readText(folder / "summary.json");
            for (const auto& leaf : JsonLeaves(text, (folder / "summary.json").string()).leaves) {
                if (leaf.path.size() == 3 && leaf.path[0] == "scene" && leaf.path[1] == "domain" && leaf.path[2] == "gravity")
                    row.gravity = std::strtod(leaf.text.c_str(), nullptr);
                if (leaf.path.size() == 3 && leaf.path[0] == "scene" && leaf.path[1] == "grains" && leaf.path[2] == "polydispersity")
                    row.polydispersity = std::strtod(leaf.text.c_str(), nullptr);
                const std::string column = columnFor(leaf.path);
                if (column.empty() || (leaf.isString && leaf.path[0] == "spectra")) continue;
                row.cells[column] = {leaf.text, leaf.isString};
                if (known.insert(column).second) (leaf.path.size() == 1 ? top : grouped).push_back(column);
            }
        }
        switch (row.status) {
            case PointStatus::done: ++counts.done; break;
            case PointStatus::failed: ++counts.failed; break;
            case PointStatus::unfinished: ++counts.unfinished; break;
            default: ++counts.pending;
        }
        rows.push_back(row);
    }
    std::vector<std::string> stats = grouped;
    stats.insert(stats.end(), top.begin(), top.end());

    std::ostringstream csv, json;
    csv << "point";
    for (const auto& key : plan.keys) csv << "," << csvCell(key);
    csv << ",status,reason";
    for (const auto& column : stats) csv << "," << column;
    csv << "\n";
    json << "{\n  \"spec\": " << jsonQuote(plan.specPath) << ",\n  \"keys\": [";
    for (size_t k = 0; k < plan.keys.size(); ++k) json << (k ? ", " : "") << jsonQuote(plan.keys[k]);
    json << "],\n  \"points\": [\n";
    auto jsonValue = [](const std::string& text, bool isString) {
        if (isString || text.empty()) return jsonQuote(text);
        char* end = nullptr;
        const double x = std::strtod(text.c_str(), &end);
        const bool number = end && *end == '\0' && std::isfinite(x);
        return number || text == "true" || text == "false" || text == "null" ? text : jsonQuote(text);
    };
    for (size_t i = 0; i < plan.points.size(); ++i) {
        const auto& point = plan.points[i];
        const auto& row = rows[i];
        csv << csvCell(point.name);
        json << "    {\"point\": " << jsonQuote(point.name) << ", \"folder\": " << jsonQuote("points/" + point.name);
        for (size_t k = 0; k < plan.keys.size(); ++k) {
            const std::string value = k < point.values.size() ? point.values[k] : "";
            csv << "," << csvCell(value);
            json << ", " << jsonQuote(plan.keys[k]) << ": " << jsonValue(value, false);
        }
        csv << "," << statusName(row.status) << "," << csvCell(row.reason);
        json << ", \"status\": " << jsonQuote(statusName(row.status)) << ", \"reason\": " << jsonQuote(row.reason);
        for (const auto& column : stats) {
            const auto it = row.cells.find(column);
            csv << "," << (it == row.cells.end() ? "" : csvCell(it->second.first));
            if (it != row.cells.end()) json << ", " << jsonQuote(column) << ": " << jsonValue(it->second.first, it->second.second);
        }
        csv << "\n";
        json << "}" << (i + 1 < plan.points.size() ? "," : "") << "\n";
    }
    json << "  ]\n}\n";
    try {
        writeFileAtomic((out / "sweep.csv").string(), csv.str());
        writeFileAtomic((out / "sweep.json").string(), json.str());
    } catch (const std::exception& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    // The figures from the same numbers (OUT/figures, sweep_figures.h).
    std::vector<SweepTableRow> table;
    for (size_t i = 0; i < plan.points.size(); ++i) {
        SweepTableRow t;
        t.point = plan.points[i].name;
        t.values = plan.points[i].values;
        t.values.resize(plan.keys.size());
        t.done = rows[i].status == PointStatus::done;
        t.gravity = rows[i].gravity, t.polydispersity = rows[i].polydispersity;
        for (const auto& [column, cell] : rows[i].cells) {
            if (cell.second) continue;
            char* end = nullptr;
            const double x = std::strtod(cell.first.c_str(), &end);
            if (end && *end == '\0' && end != cell.first.c_str()) t.numbers[column] = x;
        }
        table.push_back(std::move(t));
    }
    writeSweepFigures(plan, table, out.string());
    return counts;
}

std::string selfExecutable() {
    std::error_code ec;
    const auto path = fs::read_symlink("/proc/self/exe", ec);
    if (ec) throw CommandError(exitcode::ioFailure, "cannot find the furrow binary (/proc/self/exe): " + ec.message());
    return path.string();
}

/// The points, -j at a time, each a child process `furrow sweep SPEC -o OUT --point K`.
int runLocal(const SweepPlan& plan, const SweepOptions& options) {
    const fs::path out(options.outDir);
    FileLock sweepLock(out / "sweep.lock");
    if (!sweepLock.tryLock())
        throw CommandError(exitcode::badInput, "another furrow sweep is running in " + out.string() + " (sweep.lock is held)");
    const int jobs = std::max(1, options.jobs);
    const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    const int threads = options.threads > 0 ? options.threads : std::max(1, cores / jobs);
    const std::string exe = selfExecutable();

    std::vector<size_t> queue;
    int done = 0, failed = 0;
    for (size_t i = 0; i < plan.points.size(); ++i) {
        const PointStatus s = pointStatus(out, plan.points[i]);
        if (s == PointStatus::done) ++done;
        else if (s == PointStatus::failed && !options.retryFailed) ++failed;
        else queue.push_back(i);
    }
    const int before = done;
    if (!options.quiet)
        std::fprintf(stderr, "furrow: sweep of %zu points into %s: %d done before, %d failed before%s, %zu to run, %d at a time, %d thread%s each\n",
                     plan.points.size(), out.c_str(), done, failed, failed && !options.retryFailed ? " (--retry-failed runs them again)" : "",
                     queue.size(), jobs, threads, threads > 1 ? "s" : "");

    struct Running {
        size_t index;
        std::chrono::steady_clock::time_point start;
        std::string preparingBed;
    };
    std::map<pid_t, Running> running;
    std::set<std::string> bedsInPreparation;
    std::vector<double> pointSeconds;
    bool stopping = false;
    ProgressLine progressLine(!options.quiet);

    auto spawn = [&](size_t index) {
        const auto& point = plan.points[index];
        std::vector<std::string> args = {exe, "sweep", plan.specPath, "-o", out.string(), "--point", std::to_string(index),
                                         "--threads", std::to_string(threads), "-q"};
        if (options.allowUnstable) args.push_back("--allow-unstable");
        if (options.retryFailed) args.push_back("--retry-failed");
        for (const auto& o : options.overrides) args.insert(args.end(), {"--set", o});
        const std::string log = (out / "logs" / (point.name + ".log")).string();
        const pid_t pid = ::fork();
        if (pid < 0) throw CommandError(exitcode::ioFailure, std::string("fork: ") + std::strerror(errno));
        if (pid == 0) {
            const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
            if (fd >= 0) {
                ::dup2(fd, STDOUT_FILENO);
                ::dup2(fd, STDERR_FILENO);
                ::close(fd);
            }
            std::vector<char*> argv;
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            ::execv(exe.c_str(), argv.data());
            std::_Exit(127);
        }
        Running r{index, std::chrono::steady_clock::now(), ""};
        if (!point.bed.empty() && !fs::exists(out / "beds" / point.bed)) {
            r.preparingBed = point.bed;
            bedsInPreparation.insert(point.bed);
        }
        running.emplace(pid, r);
    };
    // "sweep: 3/12 done, 1 failed, 2 running, 6 waiting, left 4:10": the time left from the mean wall
    // time of the points finished so far, shared over the -j slots.
    auto progress = [&](bool force) {
        if (!progressLine.due(force)) return;
        const auto now = std::chrono::steady_clock::now();
        std::string left = "?";
        if (!pointSeconds.empty()) {
            double mean = 0;
            for (double s : pointSeconds) mean += s;
            mean /= static_cast<double>(pointSeconds.size());
            double work = mean * static_cast<double>(queue.size());
            for (const auto& [pid, r] : running)
                work += std::max(0.0, mean - std::chrono::duration<double>(now - r.start).count());
            left = duration(work / jobs);
        }
        char line[200];
        std::snprintf(line, sizeof line, "sweep: %d/%zu done, %d failed, %zu running, %zu waiting, left %s", done,
                      plan.points.size(), failed, running.size(), queue.size(), left.c_str());
        progressLine.show(line);
    };

    for (;;) {
        if (!stopping && options.stopRequested && *options.stopRequested) {
            stopping = true;
            for (const auto& [pid, r] : running) ::kill(pid, SIGTERM);  // each checkpoints and stops (exit 130)
        }
        if (!stopping) {
            for (auto it = queue.begin(); it != queue.end() && static_cast<int>(running.size()) < jobs;) {
                const auto& bed = plan.points[*it].bed;
                // A point whose bed another point is preparing waits for it rather than holding a slot.
                if (!bed.empty() && bedsInPreparation.count(bed) && !fs::exists(out / "beds" / bed)) {
                    ++it;
                    continue;
                }
                spawn(*it);
                it = queue.erase(it);
            }
        }
        if (running.empty() && (queue.empty() || stopping)) break;
        int status = 0;
        const pid_t pid = ::waitpid(-1, &status, WNOHANG);
        if (pid <= 0) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            progress(false);
            continue;
        }
        const auto found = running.find(pid);
        if (found == running.end()) continue;
        const Running r = found->second;
        running.erase(found);
        if (!r.preparingBed.empty()) bedsInPreparation.erase(r.preparingBed);
        const auto& point = plan.points[r.index];
        const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        const fs::path failedFile = out / "status" / (point.name + ".failed");
        if (code == exitcode::success && fs::exists(out / "points" / point.name / "summary.json")) {
            ++done;
            pointSeconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - r.start).count());
        } else if (code == exitcode::interrupted || (stopping && WIFSIGNALED(status))) {
            // stopped with a checkpoint: resumed by the next run of the sweep
        } else {
            ++failed;
            if (!fs::exists(failedFile))
                writeFileAtomic(failedFile.string(), (WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status))
                                                                          : "exit " + std::to_string(code)) +
                                                         " (see logs/" + point.name + ".log)\n");
            if (!options.quiet) {
                progressLine.finish();
                std::fprintf(stderr, "furrow: point %s failed: %s\n", point.name.c_str(), firstLine(readText(failedFile)).c_str());
            }
        }
        progress(true);
    }
    progressLine.finish();
    const TableCounts counts = writeTable(plan, out);
    if (!options.quiet)
        std::fprintf(stderr, "furrow: sweep %s: %d done (%d now), %d failed, %d unfinished, %d not started; table in %s\n",
                     stopping ? "interrupted" : "finished", counts.done, counts.done - before, counts.failed, counts.unfinished,
                     counts.pending, (out / "sweep.csv").c_str());
    if (stopping) {
        std::fprintf(stderr, "furrow: interrupted; rerun the same command to resume\n");
        return exitcode::interrupted;
    }
    return counts.failed > 0 ? exitcode::pointsFailed : exitcode::success;
}

/// OUT/sweep.sbatch: a job array with one task per point.
void writeSlurmScript(const SweepPlan& plan, const SweepOptions& options) {
    const fs::path out = fs::absolute(options.outDir).lexically_normal();
    const auto& s = options.slurmOptions;
    std::ostringstream script;
    script << "#!/bin/bash\n"
           << "# furrow sweep: " << plan.points.size() << " points of " << plan.specPath << " as a Slurm job array\n"
           << "# (written by furrow sweep --slurm). Submit:  sbatch " << (out / "sweep.sbatch").string() << "\n"
           << "# Each task runs one point (a rerun or requeued task resumes it from its checkpoint); when the\n"
           << "# tasks have ended:  furrow sweep --collect " << out.string() << "\n"
           << "# The nodes must see this binary, the spec, its scene and the output folder at the same paths.\n"
           << "#SBATCH --job-name=furrow-sweep\n"
           << "#SBATCH --array=0-" << plan.points.size() - 1 << "\n"
           << "#SBATCH --ntasks=1\n"
           << "#SBATCH --cpus-per-task=" << s.cpusPerTask << "\n"
           << "#SBATCH --output=" << (out / "logs" / "slurm-%A_%a.log").string() << "\n"
           << "#SBATCH --open-mode=append\n";
    if (!s.partition.empty()) script << "#SBATCH --partition=" << s.partition << "\n";
    if (!s.time.empty()) script << "#SBATCH --time=" << s.time << "\n#SBATCH --signal=B:TERM@120\n";  // checkpoint before the limit
    if (!s.account.empty()) script << "#SBATCH --account=" << s.account << "\n";
    if (!s.memory.empty()) script << "#SBATCH --mem=" << s.memory << "\n";
    for (const auto& extra : s.extra) script << "#SBATCH " << extra << "\n";
    script << "exec " << shellQuote(selfExecutable()) << " sweep " << shellQuote(plan.specPath) << " -o " << shellQuote(out.string())
           << " --point \"$SLURM_ARRAY_TASK_ID\" --threads \"${SLURM_CPUS_PER_TASK:-1}\" -q";
    if (options.allowUnstable) script << " --allow-unstable";
    for (const auto& o : options.overrides) script << " --set " << shellQuote(o);
    script << "\n";
    try {
        writeFileAtomic((out / "sweep.sbatch").string(), script.str());
    } catch (const std::exception& error) {
        throw CommandError(exitcode::ioFailure, error.what());
    }
    std::printf("furrow: wrote %s (%zu array tasks). Submit it with: sbatch %s ; then: furrow sweep --collect %s\n",
                (out / "sweep.sbatch").c_str(), plan.points.size(), (out / "sweep.sbatch").c_str(), out.c_str());
}

}  // namespace

int runSweep(const SweepOptions& options) {
    SweepPlan plan = loadSweepSpec(options.specPath, options.overrides);
    const fs::path out(options.outDir);
    checkOrWritePlan(plan, out);
    makeFolders(out);
    if (options.slurm) {
        writeSlurmScript(plan, options);
        return exitcode::success;
    }
    if (options.point >= 0) {
        if (static_cast<size_t>(options.point) >= plan.points.size())
            throw CommandError(exitcode::badInput, "--point " + std::to_string(options.point) + ": the sweep has points 0 to " +
                                                       std::to_string(plan.points.size() - 1));
        SweepOptions one = options;
        if (one.threads <= 0) one.threads = 0;  // the scene's numerics.threads
        return runPoint(plan, static_cast<size_t>(options.point), one);
    }
    return runLocal(plan, options);
}

int collectSweep(const std::string& outDir, bool quiet) {
    const SweepPlan plan = readSweepPlan(outDir);
    const TableCounts counts = writeTable(plan, fs::path(outDir));
    if (!quiet)
        std::fprintf(stderr, "furrow: %zu points: %d done, %d failed, %d unfinished, %d not started; table in %s\n",
                     plan.points.size(), counts.done, counts.failed, counts.unfinished, counts.pending,
                     (fs::path(outDir) / "sweep.csv").c_str());
    return counts.failed > 0 ? exitcode::pointsFailed : exitcode::success;
}

}  // namespace furrow
