// furrow — scene file parsing, checking and writing (toml++).
#include "scene_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>

#include <toml++/toml.h>
#include <unistd.h>

#include "furrow/contact_law.h"

namespace furrow {

int editDistance(const std::string& a, const std::string& b) {
    std::vector<int> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
    for (size_t i = 1; i <= a.size(); ++i) {
        int diagonal = row[0];
        row[0] = static_cast<int>(i);
        for (size_t j = 1; j <= b.size(); ++j) {
            const int up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diagonal = up;
        }
    }
    return row[b.size()];
}

namespace {

/// A coarse-grained field cell: the 19 running sums of a CoarseGrainer per block of the run (about
/// 33 blocks, io/field_recorder.h) and the 18 averaged fields (unit: bytes).
constexpr double kFieldBytesPerCell = 8.0 * (19 * 33 + 18);
constexpr double kMaxFieldCells = 4e6;

double gibibytes(double bytes) { return std::round(bytes / (1024.0 * 1024 * 1024) * 10) / 10; }

std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
    std::string best;
    int bestDistance = 1 << 30;
    for (const auto& c : candidates) {
        // A candidate that contains the word ("flat" in "flat_wall") counts as one edit away.
        const int distance = c.find(word) != std::string::npos ? 1 : editDistance(word, c);
        if (distance < bestDistance) {
            bestDistance = distance;
            best = c;
        }
    }
    return best;
}

/// One section's keys: a parser per key, and the order keys are written back in.
struct Parser {
    Scene& scene;
    const std::string& source;

    /// A node from a --set override carries the override as its source path.
    static bool fromOverride(const toml::source_region& where) { return where.path && where.path->rfind("--set ", 0) == 0; }

    [[noreturn]] void fail(const toml::source_region& where, const std::string& message) const {
        std::ostringstream out;
        if (fromOverride(where)) {
            out << source << ": " << *where.path << ": " << message;
            throw SceneFileError(out.str());
        }
        out << source;
        if (where.begin.line > 0) out << ":" << where.begin.line;
        out << ": " << message;
        throw SceneFileError(out.str());
    }

    void record(const std::string& key, const toml::node& node) {
        scene.keyLines[key] = fromOverride(node.source()) ? -1 : static_cast<int>(node.source().begin.line);
    }

    double number(const toml::node& node, const std::string& key) {
        record(key, node);
        if (auto v = node.as_floating_point()) return v->get();
        if (auto v = node.as_integer()) return static_cast<double>(v->get());
        fail(node.source(), key + " must be a number, not " + typeName(node));
    }
    std::int64_t integer(const toml::node& node, const std::string& key) {
        record(key, node);
        if (auto v = node.as_integer()) return v->get();
        if (auto v = node.as_floating_point())
            fail(node.source(), key + " must be an integer, not the float " + std::to_string(v->get()));
        fail(node.source(), key + " must be an integer, not " + typeName(node));
    }
    int smallInteger(const toml::node& node, const std::string& key) {
        const std::int64_t v = integer(node, key);
        if (v < -(1ll << 31) || v >= (1ll << 31)) fail(node.source(), key + " = " + std::to_string(v) + " is too large");
        return static_cast<int>(v);
    }
    std::int64_t steps(const toml::node& node, const std::string& key) {
        const std::int64_t v = integer(node, key);
        if (v < 0) fail(node.source(), key + " = " + std::to_string(v) + ": must be >= 0 steps");
        return v;
    }
    bool boolean(const toml::node& node, const std::string& key) {
        record(key, node);
        if (auto v = node.as_boolean()) return v->get();
        fail(node.source(), key + " must be true or false, not " + typeName(node));
    }
    std::string string(const toml::node& node, const std::string& key) {
        record(key, node);
        if (auto v = node.as_string()) return v->get();
        fail(node.source(), key + " must be a string, not " + typeName(node));
    }
    template <class Enum>
    Enum choice(const toml::node& node, const std::string& key, const std::vector<std::pair<std::string, Enum>>& options) {
        const std::string value = string(node, key);
        std::vector<std::string> names;
        for (const auto& [name, e] : options) {
            if (name == value) return e;
            names.push_back(name);
        }
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + ("\"" + n + "\"");
        fail(node.source(), key + " = \"" + value + "\" is not one of " + list + " (did you mean \"" +
                                nearest(value, names) + "\"?)");
    }

    static std::string typeName(const toml::node& node) {
        switch (node.type()) {
            case toml::node_type::table: return "a table";
            case toml::node_type::array: return "an array";
            case toml::node_type::string: return "a string";
            case toml::node_type::integer: return "an integer";
            case toml::node_type::floating_point: return "a float";
            case toml::node_type::boolean: return "a boolean";
            default: return "a date or time";
        }
    }

    using KeyParser = std::function<void(const toml::node&, const std::string& dotted)>;

    void section(const toml::table& table, const std::string& name, const std::vector<std::pair<std::string, KeyParser>>& keys) {
        std::vector<std::string> names;
        for (const auto& [key, parser] : keys) names.push_back(key);
        for (auto&& [key, node] : table) {
            const std::string k(key.str());
            const std::string dotted = name.empty() ? k : name + "." + k;
            auto it = std::find_if(keys.begin(), keys.end(), [&](const auto& entry) { return entry.first == k; });
            if (it == keys.end()) {
                const std::string suggestion = nearest(k, names);
                fail(key.source(), "unknown key " + dotted + "; did you mean " +
                                       (name.empty() ? suggestion : name + "." + suggestion) + "?");
            }
            it->second(node, dotted);
        }
    }

    const toml::table& table(const toml::node& node, const std::string& key) {
        record(key, node);
        if (auto t = node.as_table()) return *t;
        fail(node.source(), key + " must be a table ([" + key + "]), not " + typeName(node));
    }
};

/// Moves every key of src into dst, recursing into tables both have.
void mergeTable(toml::table& dst, toml::table& src) {
    for (auto&& [key, node] : src) {
        auto* existing = dst.get(key);
        if (existing && existing->is_table() && node.is_table()) {
            mergeTable(*existing->as_table(), *node.as_table());
            continue;
        }
        node.visit([&, k = toml::key(key)](auto&& value) { dst.insert_or_assign(k, std::move(value)); });
    }
}

/// Applies one "KEY=VALUE" override (TOML value; a bare word is a string) to the parsed scene.
void applyOverride(toml::table& root, const std::string& sourceName, const std::string& item) {
    const std::string tag = "--set " + item;
    const auto eq = item.find('=');
    auto trim = [](std::string t) {
        const auto a = t.find_first_not_of(" \t"), b = t.find_last_not_of(" \t");
        return a == std::string::npos ? std::string() : t.substr(a, b - a + 1);
    };
    if (eq == std::string::npos || trim(item.substr(0, eq)).empty())
        throw SceneFileError(sourceName + ": " + tag + ": expected KEY=VALUE, e.g. --set run.total_time=5");
    // A control character (a newline above all) would let the value carry TOML of its own
    // ("1\n[grains]\ncount=5"): refuse it; a tab around the '=' is only spacing.
    for (char c : item)
        if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f) {
            char code[8];
            std::snprintf(code, sizeof code, "0x%02x", static_cast<unsigned char>(c));
            throw SceneFileError(sourceName + ": --set: the value holds the control character " + std::string(code) +
                                 (c == '\n' ? " (a newline)" : "") + "; give one KEY=VALUE per --set, on one line");
        }
    const std::string key = trim(item.substr(0, eq)), value = trim(item.substr(eq + 1));
    if (key.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") != std::string::npos)
        throw SceneFileError(sourceName + ": " + tag + ": KEY must be a dotted key such as plow.angle");
    toml::table overlay;
    try {
        overlay = toml::parse(key + " = " + value, tag);
    } catch (const toml::parse_error&) {
        std::string quoted = "\"";
        for (char c : value) {
            if (c == '"' || c == '\\') quoted += '\\';
            quoted += c;
        }
        try {
            overlay = toml::parse(key + " = " + quoted + "\"", tag);
        } catch (const toml::parse_error& error) {
            throw SceneFileError(sourceName + ": " + tag + ": " + std::string(error.description()));
        }
    }
    // A key under a value that is not a table ("plow.angle.x=1") is refused by the section parsers.
    mergeTable(root, overlay);
}

}  // namespace

CoarseGrainSettings fieldGrid(const FieldsParams& f, double plowTipHeldY) {
    CoarseGrainSettings g;
    g.frame = f.frame;
    g.kernel = f.kernel;
    g.width = f.width;
    g.cellSize = f.cellSize;
    g.originX = f.xMin;
    g.originY = f.yMin + (f.frame == CoarseGrainFrame::plow ? plowTipHeldY : 0.0);
    g.nx = std::max(1, static_cast<int>(std::lround((f.xMax - f.xMin) / f.cellSize)));
    g.ny = std::max(1, static_cast<int>(std::lround((f.yMax - f.yMin) / f.cellSize)));
    return g;
}

Scene parseScene(const std::string& text, const std::string& sourceName, const std::string& baseDir,
                 const std::vector<std::string>& overrides) {
    Scene scene;
    scene.sourceName = sourceName;
    toml::table root;
    try {
        root = toml::parse(text, sourceName);
    } catch (const toml::parse_error& error) {
        std::ostringstream out;
        out << sourceName << ":" << error.source().begin.line << ": malformed TOML: " << error.description();
        throw SceneFileError(out.str());
    }
    for (const auto& item : overrides) applyOverride(root, sourceName, item);
    Parser p{scene, scene.sourceName};
    auto& s = scene.params;
    auto& run = scene.run;
    const toml::node* etaNode = nullptr;
    const toml::node* restitutionNode = nullptr;
    std::vector<const toml::node*> grainNodes;

    auto grains = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"count", [&](auto& n, auto& k) { s.grains.count = p.smallInteger(n, k); }},
                   {"polydispersity", [&](auto& n, auto& k) { s.grains.polydispersity = p.number(n, k); }},
                   {"list", [&](auto& n, auto& k) {
                        p.record(k, n);
                        const auto* array = n.as_array();
                        if (!array)
                            p.fail(n.source(), k + " must be an array of tables ([[grains.list]]), not " + Parser::typeName(n));
                        if (array->empty())
                            p.fail(n.source(), k + " is empty: list at least one grain ([[grains.list]] with x and y), "
                                               "or remove " + k + " to prepare a bed of grains.count grains");
                        for (size_t i = 0; i < array->size(); ++i) {
                            const auto& entry = *array->get(i);
                            const std::string item = k + "[" + std::to_string(i) + "]";
                            ExplicitGrain g;
                            p.section(p.table(entry, item), item,
                                      {{"x", [&](auto& m, auto& kk) { g.x = p.number(m, kk); }},
                                       {"y", [&](auto& m, auto& kk) { g.y = p.number(m, kk); }},
                                       {"radius", [&](auto& m, auto& kk) { g.radius = p.number(m, kk); }},
                                       {"vx", [&](auto& m, auto& kk) { g.vx = p.number(m, kk); }},
                                       {"vy", [&](auto& m, auto& kk) { g.vy = p.number(m, kk); }},
                                       {"spin", [&](auto& m, auto& kk) { g.spin = p.number(m, kk); }}});
                            s.grains.explicitGrains.push_back(g);
                            grainNodes.push_back(&entry);
                        }
                    }}});
    };
    auto material = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"stiffness", [&](auto& n, auto& k) { s.material.stiffness = p.number(n, k); }},
                   {"restitution", [&](auto& n, auto& k) { s.material.restitution = p.number(n, k); restitutionNode = &n; }},
                   {"eta", [&](auto& n, auto& k) { s.material.eta = p.number(n, k); etaNode = &n; }},
                   {"friction", [&](auto& n, auto& k) { s.material.friction = p.number(n, k); }},
                   {"tangential_damping", [&](auto& n, auto& k) { s.material.tangentialDamping = p.number(n, k); }},
                   {"tangential_model", [&](auto& n, auto& k) {
                        s.material.tangentialModel = p.choice<TangentialModel>(
                            n, k, {{"regularized_coulomb", TangentialModel::regularizedCoulomb},
                                   {"spring", TangentialModel::spring}});
                    }},
                   {"tangential_stiffness_ratio",
                    [&](auto& n, auto& k) { s.material.tangentialStiffnessRatio = p.number(n, k); }}});
    };
    auto domain = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"length", [&](auto& n, auto& k) { s.domain.length = p.number(n, k); }},
                   {"gravity", [&](auto& n, auto& k) { s.domain.gravity = p.number(n, k); }},
                   {"floor", [&](auto& n, auto& k) {
                        s.domain.floor = p.choice<FloorKind>(n, k, {{"frozen_grains", FloorKind::frozenGrains},
                                                                    {"flat_wall", FloorKind::flatWall},
                                                                    {"none", FloorKind::none}});
                    }}});
    };
    auto numerics = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"dt_over_tau", [&](auto& n, auto& k) { s.numerics.timeStepOverTau = p.number(n, k); }},
                   {"skin", [&](auto& n, auto& k) { s.numerics.skin = p.number(n, k); }},
                   {"sort_interval", [&](auto& n, auto& k) { s.numerics.sortInterval = p.smallInteger(n, k); }},
                   {"threads", [&](auto& n, auto& k) { s.numerics.threads = p.smallInteger(n, k); }},
                   {"max_overlap_fraction", [&](auto& n, auto& k) { s.numerics.maxOverlapFraction = p.number(n, k); }}});
    };
    auto preparation = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"seed", [&](auto& n, auto& k) {
                        const auto v = p.integer(n, k);
                        if (v < 0) p.fail(n.source(), k + " = " + std::to_string(v) + ": must be >= 0");
                        s.preparation.seed = static_cast<std::uint64_t>(v);
                    }},
                   {"drop_packing_fraction", [&](auto& n, auto& k) { s.preparation.dropPackingFraction = p.number(n, k); }},
                   {"drop_speed", [&](auto& n, auto& k) { s.preparation.dropSpeed = p.number(n, k); }},
                   {"settled_kinetic_energy", [&](auto& n, auto& k) { s.preparation.settledKineticEnergy = p.number(n, k); }},
                   {"max_settle_time", [&](auto& n, auto& k) { s.preparation.maxSettleTime = p.number(n, k); }}});
    };
    auto plow = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"enabled", [&](auto& n, auto& k) { s.plow.enabled = p.boolean(n, k); }},
                   {"length", [&](auto& n, auto& k) { s.plow.bladeLength = p.number(n, k); }},
                   {"angle", [&](auto& n, auto& k) { s.plow.angleOfAttack = p.number(n, k); }},
                   {"disk_diameter", [&](auto& n, auto& k) { s.plow.diskDiameter = p.number(n, k); }},
                   {"disk_spacing", [&](auto& n, auto& k) { s.plow.diskSpacingFraction = p.number(n, k); }},
                   {"speed", [&](auto& n, auto& k) { s.plow.speed = p.number(n, k); }},
                   {"tip_depth", [&](auto& n, auto& k) { s.plow.tipDepth = p.number(n, k); }},
                   {"start_clearance", [&](auto& n, auto& k) { s.plow.startClearance = p.number(n, k); }},
                   {"lowering_speed", [&](auto& n, auto& k) { s.plow.loweringSpeed = p.number(n, k); }},
                   {"start_x", [&](auto& n, auto& k) { s.plow.startX = p.number(n, k); }},
                   {"hold_time", [&](auto& n, auto& k) {
                        run.holdTime = p.number(n, k);
                        if (!(*run.holdTime > 0) || !std::isfinite(*run.holdTime))
                            p.fail(n.source(), k + " = " + std::to_string(*run.holdTime) + ": must be > 0");
                    }}});
    };
    auto measurement = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name,
                  {{"profile_bin_width", [&](auto& n, auto& k) { s.measurement.profileBinWidth = p.number(n, k); }},
                   {"profile_interval", [&](auto& n, auto& k) { s.measurement.profileInterval = p.smallInteger(n, k); }},
                   {"avalanche_angle", [&](auto& n, auto& k) { s.measurement.defaultAvalancheAngle = p.number(n, k); }},
                   {"contact_gap_tolerance",
                    [&](auto& n, auto& k) { s.measurement.contactGapTolerance = p.number(n, k); }}});
    };
    auto runSection = [&](const toml::node& node, const std::string& name) {
        auto positiveTime = [&](const toml::node& n, const std::string& k) {
            const double v = p.number(n, k);
            if (!(v >= 0) || !std::isfinite(v)) p.fail(n.source(), k + " = " + std::to_string(v) + ": must be >= 0");
            return v;
        };
        p.section(p.table(node, name), name,
                  {{"total_time", [&](auto& n, auto& k) {
                        run.totalTime = positiveTime(n, k);
                        if (run.totalTime <= 0) p.fail(n.source(), k + ": must be > 0");
                    }},
                   {"sample_interval", [&](auto& n, auto& k) {
                        run.sampleInterval = p.steps(n, k);
                        if (run.sampleInterval < 1) p.fail(n.source(), k + " = 0: must be at least 1 step");
                    }},
                   {"checkpoint_interval", [&](auto& n, auto& k) { run.checkpointInterval = p.steps(n, k); }},
                   {"snapshot_interval", [&](auto& n, auto& k) { run.snapshotInterval = p.steps(n, k); }},
                   {"steady_state_start", [&](auto& n, auto& k) {
                        if (n.is_string()) {
                            if (p.string(n, k) != "auto") p.fail(n.source(), k + " must be a time or \"auto\"");
                            run.steadyStateStart.reset();
                        } else {
                            run.steadyStateStart = positiveTime(n, k);
                        }
                    }},
                   {"steady_state_end", [&](auto& n, auto& k) { run.steadyStateEnd = positiveTime(n, k); }},
                   {"error_blocks", [&](auto& n, auto& k) {
                        run.errorBlocks = p.smallInteger(n, k);
                        if (run.errorBlocks < 2 || run.errorBlocks > 1000)
                            p.fail(n.source(), k + " = " + std::to_string(run.errorBlocks) + ": must be in [2, 1000]");
                    }}});
    };
    auto bed = [&](const toml::node& node, const std::string& name) {
        p.section(p.table(node, name), name, {{"file", [&](auto& n, auto& k) {
                                                   std::filesystem::path file(p.string(n, k));
                                                   if (file.is_relative()) file = std::filesystem::path(baseDir) / file;
                                                   run.bedFile = file.lexically_normal().string();
                                               }}});
    };
    const toml::node* fieldsNode = nullptr;
    auto fields = [&](const toml::node& node, const std::string& name) {
        auto& f = run.fields;
        f.enabled = true;  // a [fields] section turns them on unless it says enabled = false
        fieldsNode = &node;
        auto positive = [&](const toml::node& n, const std::string& k) {
            const double v = p.number(n, k);
            if (!(v > 0) || !std::isfinite(v)) p.fail(n.source(), k + " = " + std::to_string(v) + ": must be > 0");
            return v;
        };
        auto finite = [&](const toml::node& n, const std::string& k) {
            const double v = p.number(n, k);
            if (!std::isfinite(v)) p.fail(n.source(), k + " must be finite");
            return v;
        };
        p.section(p.table(node, name), name,
                  {{"enabled", [&](auto& n, auto& k) { f.enabled = p.boolean(n, k); }},
                   {"frame", [&](auto& n, auto& k) {
                        f.frame = p.choice<CoarseGrainFrame>(n, k, {{"plow", CoarseGrainFrame::plow}, {"lab", CoarseGrainFrame::lab}});
                    }},
                   {"kernel", [&](auto& n, auto& k) {
                        f.kernel = p.choice<CoarseGrainKernel>(n, k, {{"gaussian", CoarseGrainKernel::gaussian},
                                                                      {"lucy", CoarseGrainKernel::lucy}});
                    }},
                   {"width", [&](auto& n, auto& k) { f.width = positive(n, k); }},
                   {"cell_size", [&](auto& n, auto& k) { f.cellSize = positive(n, k); }},
                   {"x_min", [&](auto& n, auto& k) { f.xMin = finite(n, k); }},
                   {"x_max", [&](auto& n, auto& k) { f.xMax = finite(n, k); }},
                   {"y_min", [&](auto& n, auto& k) { f.yMin = finite(n, k); }},
                   {"y_max", [&](auto& n, auto& k) { f.yMax = finite(n, k); }},
                   {"sample_interval", [&](auto& n, auto& k) {
                        f.sampleInterval = p.steps(n, k);
                        if (f.sampleInterval < 1) p.fail(n.source(), k + " = 0: must be at least 1 step");
                    }},
                   {"start", [&](auto& n, auto& k) {
                        if (n.is_string()) {
                            if (p.string(n, k) != "steady")
                                p.fail(n.source(), k + " must be a time or \"steady\" (the steady-state window)");
                            f.start.reset();
                        } else {
                            f.start = p.number(n, k);
                            if (!(*f.start >= 0) || !std::isfinite(*f.start)) p.fail(n.source(), k + ": must be a time >= 0");
                        }
                    }}});
    };

    p.section(root, "",
              {{"name", [&](auto& n, auto& k) { s.name = p.string(n, k); }},
               {"description", [&](auto& n, auto& k) { p.string(n, k); }},
               {"grains", grains},
               {"material", material},
               {"domain", domain},
               {"numerics", numerics},
               {"preparation", preparation},
               {"plow", plow},
               {"measurement", measurement},
               {"run", runSection},
               {"bed", bed},
               {"fields", fields}});

    if (etaNode && restitutionNode)
        p.fail(etaNode->source(), "material.eta and material.restitution (line " +
                                      std::to_string(restitutionNode->source().begin.line) +
                                      ") are both given; give one (restitution = 0.8 derives eta for two mean disks, "
                                      "eta = 7.085 is the paper's literal value)");
    if (run.steadyStateStart && run.steadyStateEnd && *run.steadyStateEnd <= *run.steadyStateStart)
        p.fail(root["run"]["steady_state_end"].node()->source(), "run.steady_state_end must be after run.steady_state_start");

    if (fieldsNode && run.fields.enabled) {
        const auto& f = run.fields;
        auto at = [&](const char* key) -> const toml::node& {
            const auto* n = root["fields"][key].node();
            return n ? *n : *fieldsNode;
        };
        if (!(f.xMax > f.xMin)) p.fail(at("x_max").source(), "fields.x_max must be larger than fields.x_min");
        if (!(f.yMax > f.yMin)) p.fail(at("y_max").source(), "fields.y_max must be larger than fields.y_min");
        if (s.domain.length > 0 && f.xMax - f.xMin > s.domain.length * (1 + 1e-12))
            p.fail(at("x_max").source(), "the fields grid (x_max - x_min = " + std::to_string(f.xMax - f.xMin) +
                                             " d) is wider than domain.length = " + std::to_string(s.domain.length) + " d");
        const double cutoff = f.kernel == CoarseGrainKernel::gaussian ? 3 * f.width : f.width;
        if (s.domain.length > 0 && cutoff >= s.domain.length / 2)
            p.fail(at("width").source(), "fields.width = " + std::to_string(f.width) + ": the kernel's reach (" +
                                             std::to_string(cutoff) + " d) must be below domain.length / 2");
        if (f.frame == CoarseGrainFrame::plow && !s.plow.enabled)
            p.fail(at("frame").source(), "fields.frame = \"plow\" needs a plow; use frame = \"lab\" (or enable the plow)");
        // Counted in doubles: a tiny cell size overflows an int long before it reaches the limit.
        const double cells = std::max(1.0, std::round((f.xMax - f.xMin) / f.cellSize)) *
                             std::max(1.0, std::round((f.yMax - f.yMin) / f.cellSize));
        if (!(cells <= kMaxFieldCells)) {
            std::ostringstream message;
            message << "fields.cell_size = " << f.cellSize << " makes a grid of " << cells << " cells (about "
                    << gibibytes(cells * kFieldBytesPerCell) << " GiB); at most " << kMaxFieldCells
                    << " cells: raise fields.cell_size";
            p.fail(at("cell_size").source(), message.str());
        }
    }

    // Overlapping explicit grains start with a violent force: refuse them here, with their lines.
    const auto& list = s.grains.explicitGrains;
    if (list.size() <= 5000) {
        const double length = s.domain.length > 0 ? s.domain.length : 1e300;
        for (size_t i = 0; i < list.size(); ++i)
            for (size_t j = i + 1; j < list.size(); ++j) {
                double dx = list[i].x - list[j].x;
                dx -= length * std::nearbyint(dx / length);
                const double dy = list[i].y - list[j].y;
                const double reach = list[i].radius + list[j].radius;
                if (dx * dx + dy * dy < reach * reach * (1 - 1e-9)) {
                    std::ostringstream message;
                    message << "grains.list[" << i << "] and grains.list[" << j << "] (line "
                            << grainNodes[j]->source().begin.line << ") overlap by "
                            << reach - std::sqrt(dx * dx + dy * dy) << " d: move them apart";
                    p.fail(grainNodes[i]->source(), message.str());
                }
            }
    }
    return scene;
}

Scene loadSceneFile(const std::string& path, const std::vector<std::string>& overrides) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw SceneFileError(path + ": cannot open scene file");
    std::ostringstream text;
    text << in.rdbuf();
    const auto base = std::filesystem::path(path).parent_path();
    return parseScene(text.str(), path, base.empty() ? "." : base.string(), overrides);
}

double estimatedSceneBytes(const Scene& scene, const Model& model) {
    const auto& s = scene.params;
    const double grains = s.grains.explicitGrains.empty() ? s.grains.count : static_cast<double>(s.grains.explicitGrains.size());
    // Per body: the state's arrays (12 doubles), the derived masses, the neighbour list's rows of about
    // eight partners (index, pair forces, spring stretch, reverse index: 48 bytes each), the sort's
    // copies and the recording buffers: about 1 KiB, rounded up.
    const double perGrain = 1024;
    // The neighbour grid over the bed as it is dropped (drop packing fraction, so taller than settled).
    const double cell = 2 * model.maxGrainRadius + s.numerics.skin;
    const double dropHeight = grains * std::numbers::pi * model.maxGrainRadius * model.maxGrainRadius /
                              (s.preparation.dropPackingFraction * s.domain.length);
    const double gridCells = (s.domain.length / cell + 1) * (dropHeight / cell + 2);
    const double floorGrains = s.domain.floor == FloorKind::frozenGrains ? s.domain.length / (1 - s.grains.polydispersity) : 0;
    double bytes = (grains + floorGrains) * perGrain + gridCells * 16 + s.domain.length * 64;
    if (scene.run.fields.enabled) {
        const auto& f = scene.run.fields;
        bytes += std::max(1.0, (f.xMax - f.xMin) / f.cellSize) * std::max(1.0, (f.yMax - f.yMin) / f.cellSize) * kFieldBytesPerCell;
    }
    return bytes;
}

double physicalMemoryBytes() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && size > 0 ? static_cast<double>(pages) * static_cast<double>(size) : 0.0;
}

Model checkScene(const Scene& scene, bool allowUnstable) {
    Model model;
    try {
        model = makeModel(scene.params);
    } catch (const ParameterError& error) {
        // Messages start with the field name ("plow.angle = ..." or "grains.list[3].x = ..."): add its line.
        const std::string message = error.what();
        std::string field = message.substr(0, message.find_first_of(" :"));
        int line = 0;
        for (std::string key = field; !key.empty(); key = key.substr(0, std::min(key.find_last_of(".["), key.size()))) {
            if (auto it = scene.keyLines.find(key); it != scene.keyLines.end()) {
                line = it->second;
                break;
            }
            if (key.find_last_of(".[") == std::string::npos) break;
        }
        if (line < 0) throw SceneFileError(scene.sourceName + ": --set " + field + ": " + message);
        throw SceneFileError(scene.sourceName + (line > 0 ? ":" + std::to_string(line) : "") + ": " + message +
                             (line > 0 ? "" : " (the default value; set it in the scene)"));
    }
    auto lineOf = [&](const std::string& key) {
        const auto it = scene.keyLines.find(key);
        if (it == scene.keyLines.end()) return scene.sourceName + ": ";
        if (it->second < 0) return scene.sourceName + ": --set " + key + ": ";
        return scene.sourceName + ":" + std::to_string(it->second) + ": ";
    };
    // The run's length in steps: a step counter and a time that stay exact.
    for (const auto& [key, time] : {std::pair<std::string, double>{"run.total_time", scene.run.totalTime},
                                    {"plow.hold_time", scene.run.holdTime.value_or(0.0)}}) {
        const double steps = time / model.timeStep;
        if (!(steps <= kMaxRunSteps)) {
            std::ostringstream out;
            out << lineOf(key) << key << " = " << time << " is " << steps << " steps of dt = " << model.timeStep
                << "; a run has at most " << kMaxRunSteps << " steps";
            throw SceneFileError(out.str());
        }
    }
    // Memory: refuse a scene this machine cannot hold, with the estimate.
    const double need = estimatedSceneBytes(scene, model), have = physicalMemoryBytes();
    if (have > 0 && need > have) {
        std::ostringstream out;
        const bool listed = !scene.params.grains.explicitGrains.empty();
        Scene withoutFields = scene;
        withoutFields.run.fields.enabled = false;
        const bool fieldsMost = estimatedSceneBytes(withoutFields, model) < 0.5 * need;
        const std::string key = fieldsMost ? "fields.cell_size" : listed ? "grains.list" : "grains.count";
        out << lineOf(key) << "the scene needs about " << gibibytes(need) << " GiB of memory ("
            << (listed ? scene.params.grains.explicitGrains.size() : static_cast<size_t>(scene.params.grains.count))
            << " grains, domain.length = " << scene.params.domain.length << " d"
            << (scene.run.fields.enabled ? ", the fields grid" : "") << "); this machine has " << gibibytes(have)
            << " GiB: fewer grains, a shorter domain or a coarser fields grid";
        throw SceneFileError(out.str());
    }
    if (!allowUnstable && model.timeStep >= model.stableTimeStep) {
        std::ostringstream out;
        out << scene.sourceName;
        if (auto it = scene.keyLines.find("numerics.dt_over_tau"); it != scene.keyLines.end()) out << ":" << it->second;
        out << ": numerics.dt_over_tau = " << scene.params.numerics.timeStepOverTau
            << " is past the velocity-Verlet stability limit dt/tau < " << model.stableTimeStep / model.tau
            << " (set by the " << model.stiffestPair << "); lower it (0.01 is the paper's) or pass --allow-unstable";
        throw SceneFileError(out.str());
    }
    return model;
}

namespace {

toml::table sceneTable(const Scene& scene) {
    const auto& s = scene.params;
    const auto& run = scene.run;
    toml::table root;
    root.insert("name", s.name);

    toml::table grains{{"count", s.grains.count}, {"polydispersity", s.grains.polydispersity}};
    if (!s.grains.explicitGrains.empty()) {
        toml::array list;
        for (const auto& g : s.grains.explicitGrains)
            list.push_back(toml::table{{"x", g.x}, {"y", g.y}, {"radius", g.radius}, {"vx", g.vx}, {"vy", g.vy}, {"spin", g.spin}});
        grains.insert("list", std::move(list));
    }
    root.insert("grains", std::move(grains));

    const auto& m = s.material;
    toml::table material{{"stiffness", m.stiffness},
                         {"friction", m.friction},
                         {"tangential_damping", m.tangentialDamping},
                         {"tangential_model", m.tangentialModel == TangentialModel::spring ? "spring" : "regularized_coulomb"},
                         {"tangential_stiffness_ratio", m.tangentialStiffnessRatio}};
    if (m.restitution) material.insert("restitution", *m.restitution);
    if (m.eta) material.insert("eta", *m.eta);
    root.insert("material", std::move(material));

    const char* floor = s.domain.floor == FloorKind::frozenGrains ? "frozen_grains"
                        : s.domain.floor == FloorKind::flatWall   ? "flat_wall"
                                                                  : "none";
    root.insert("domain", toml::table{{"length", s.domain.length}, {"gravity", s.domain.gravity}, {"floor", floor}});
    const auto& n = s.numerics;
    root.insert("numerics", toml::table{{"dt_over_tau", n.timeStepOverTau},
                                        {"skin", n.skin},
                                        {"sort_interval", n.sortInterval},
                                        {"threads", n.threads},
                                        {"max_overlap_fraction", n.maxOverlapFraction}});
    const auto& pr = s.preparation;
    root.insert("preparation", toml::table{{"seed", static_cast<std::int64_t>(pr.seed)},
                                           {"drop_packing_fraction", pr.dropPackingFraction},
                                           {"drop_speed", pr.dropSpeed},
                                           {"settled_kinetic_energy", pr.settledKineticEnergy},
                                           {"max_settle_time", pr.maxSettleTime}});
    const auto& b = s.plow;
    toml::table plow{{"enabled", b.enabled},
                     {"length", b.bladeLength},
                     {"angle", b.angleOfAttack},
                     {"disk_diameter", b.diskDiameter},
                     {"disk_spacing", b.diskSpacingFraction},
                     {"speed", b.speed},
                     {"tip_depth", b.tipDepth},
                     {"start_clearance", b.startClearance},
                     {"lowering_speed", b.loweringSpeed},
                     {"start_x", b.startX}};
    if (run.holdTime) plow.insert("hold_time", *run.holdTime);
    root.insert("plow", std::move(plow));
    const auto& me = s.measurement;
    root.insert("measurement", toml::table{{"profile_bin_width", me.profileBinWidth},
                                           {"profile_interval", me.profileInterval},
                                           {"avalanche_angle", me.defaultAvalancheAngle},
                                           {"contact_gap_tolerance", me.contactGapTolerance}});
    toml::table runTable{{"total_time", run.totalTime},
                         {"sample_interval", run.sampleInterval},
                         {"checkpoint_interval", run.checkpointInterval},
                         {"snapshot_interval", run.snapshotInterval},
                         {"error_blocks", run.errorBlocks}};
    if (run.steadyStateStart) runTable.insert("steady_state_start", *run.steadyStateStart);
    else runTable.insert("steady_state_start", "auto");
    if (run.steadyStateEnd) runTable.insert("steady_state_end", *run.steadyStateEnd);
    root.insert("run", std::move(runTable));
    if (!run.bedFile.empty())
        root.insert("bed", toml::table{{"file", std::filesystem::absolute(run.bedFile).lexically_normal().string()}});
    if (run.fields.enabled) {
        const auto& f = run.fields;
        toml::table fields{{"enabled", true},
                           {"frame", f.frame == CoarseGrainFrame::plow ? "plow" : "lab"},
                           {"kernel", f.kernel == CoarseGrainKernel::gaussian ? "gaussian" : "lucy"},
                           {"width", f.width},
                           {"cell_size", f.cellSize},
                           {"x_min", f.xMin},
                           {"x_max", f.xMax},
                           {"y_min", f.yMin},
                           {"y_max", f.yMax},
                           {"sample_interval", f.sampleInterval}};
        if (f.start) fields.insert("start", *f.start);
        else fields.insert("start", "steady");
        root.insert("fields", std::move(fields));
    }
    return root;
}

}  // namespace

std::string sceneToToml(const Scene& scene) {
    std::ostringstream out;
    out << "# furrow scene, every parameter written out (units: d, m̄, sqrt(d/g); see MODEL.md)\n";
    // Strings as basic strings with escapes only: a multi-line string drops a leading newline and a
    // literal one cannot hold three single quotes or control characters: neither would read back exactly.
    constexpr auto flags = toml::toml_formatter::default_flags & ~(toml::format_flags::allow_literal_strings |
                                                                   toml::format_flags::allow_multi_line_strings |
                                                                   toml::format_flags::allow_real_tabs_in_strings);
    out << toml::toml_formatter{sceneTable(scene), flags} << "\n";
    return out.str();
}

std::string sceneToJson(const Scene& scene) {
    std::ostringstream out;
    out << toml::json_formatter{sceneTable(scene)};
    return out.str();
}

}  // namespace furrow
