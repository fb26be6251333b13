// furrow — scene file parsing, checking and writing (toml++).
#include "scene_file.h"

#include "scene_keys.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <numbers>
#include <optional>
#include <type_traits>
#include <sstream>

#include <toml++/toml.h>
#include <unistd.h>

#include "bed_file.h"
#include "furrow/contact_law.h"
#include "toml_guard.h"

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
    bool parsed = false;
    try {
        guardTomlText(key + " = " + value, tag);  // the packaged toml++'s faults (io/toml_guard.h)
        overlay = toml::parse(key + " = " + value, tag);
        parsed = true;
    } catch (const toml::parse_error&) {
    } catch (const SceneFileError&) {
    }
    if (!parsed) {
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

// ---------------------------------------------------------------------------------------------
// The scene schema: one row per key. A row reads its key from TOML (type checked, line recorded),
// writes it back, and exposes its value as a number for the range check.

// Each row names only the fields it sets (designated initializers); the rest keep their defaults.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

/// What parsing carries besides the scene: where relative paths start and the nodes that cross-key
/// checks name.
struct ParseContext {
    std::string baseDir;
    const toml::node* eta = nullptr;
    const toml::node* restitution = nullptr;
    const toml::node* fields = nullptr;
    std::vector<const toml::node*> grainNodes;
};

struct Row {
    SceneKey key;
    std::function<void(Parser&, const toml::node&, const std::string& dotted, Scene&, ParseContext&)> read;
    std::function<void(const Scene&, toml::table& section, const std::string& leaf)> write;
    std::function<std::optional<double>(const Scene&)> number;  ///< the value the range applies to
    std::function<bool(const Scene&)> applies;                  ///< whether the range is checked
    std::function<double&(ExplicitGrain&)> grainField;          ///< grains.list[].* rows only
    std::ptrdiff_t paramOffset = -1;  ///< the member's ParamField offset in SceneParams (-1: not an engine parameter)
    std::ptrdiff_t grainOffset = -1;  ///< grains.list[].* rows: the member's offset in ExplicitGrain
};

/// The ParamField offset of the member a row's accessor reaches, or -1 when it is not in SceneParams
/// (run.*, fields.*: furrow's own settings).
template <class Get>
std::ptrdiff_t paramOffsetOf(Get get) {
    static Scene probe;
    const char* member = reinterpret_cast<const char*>(&get(probe));
    const std::ptrdiff_t offset = member - reinterpret_cast<const char*>(&probe.params);
    return offset >= 0 && offset < static_cast<std::ptrdiff_t>(sizeof(SceneParams)) ? offset : -1;
}

// Ranges of furrow's own settings (run.*, fields.*); the engine's come from furrow/params.h.
constexpr auto above = ParamRange::above;
constexpr auto atLeast = ParamRange::atLeast;
constexpr auto between = ParamRange::between;

bool always(const Scene&) { return true; }
bool plowEnabled(const Scene& s) { return s.params.plow.enabled; }
bool oscillatingPlow(const Scene& s) { return s.params.plow.enabled && s.params.plow.mode == PlowMode::oscillating; }
bool freePlow(const Scene& s) { return s.params.plow.enabled && s.params.plow.mode == PlowMode::free; }
bool springModel(const Scene& s) { return s.params.material.tangentialModel == TangentialModel::spring; }
bool adaptiveActivity(const Scene& s) { return s.params.numerics.activity == ActivityMode::adaptive; }
bool noListedGrains(const Scene& s) { return s.params.grains.explicitGrains.empty(); }
bool fieldsEnabled(const Scene& s) { return s.run.fields.enabled; }

std::string leafOf(const std::string& name) { return name.substr(name.find_last_of('.') + 1); }

template <class Get>
Row numberRow(SceneKey key, Get get, bool (*applies)(const Scene&) = always) {
    key.type = SceneKeyType::number;
    Row row{std::move(key)};
    row.paramOffset = paramOffsetOf(get);
    row.read = [get](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) { get(s) = p.number(n, k); };
    row.write = [get](const Scene& s, toml::table& t, const std::string& leaf) { t.insert(leaf, get(s)); };
    row.number = [get](const Scene& s) { return std::optional<double>(get(s)); };
    row.applies = applies;
    return row;
}

/// An optional number: unset unless the file gives it (written only when set).
template <class Get>
Row optionalRow(SceneKey key, Get get, bool (*applies)(const Scene&) = always) {
    key.type = SceneKeyType::number;
    Row row{std::move(key)};
    row.paramOffset = paramOffsetOf(get);
    row.read = [get](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) { get(s) = p.number(n, k); };
    row.write = [get](const Scene& s, toml::table& t, const std::string& leaf) {
        if (get(s)) t.insert(leaf, *get(s));
    };
    row.number = [get](const Scene& s) { return get(s); };
    row.applies = applies;
    return row;
}

/// A number or one word that means "unset" ("auto", "steady"); written as the word when unset.
template <class Get>
Row numberOrWordRow(SceneKey key, Get get) {
    key.type = SceneKeyType::numberOrWord;
    Row row{std::move(key)};
    row.paramOffset = paramOffsetOf(get);
    const std::string word = row.key.choices.at(0), what = row.key.doc;
    row.read = [get, word](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) {
        if (n.is_string()) {
            if (p.string(n, k) != word) p.fail(n.source(), k + " must be a time or \"" + word + "\"");
            get(s).reset();
        } else {
            get(s) = p.number(n, k);
        }
    };
    row.write = [get, word](const Scene& s, toml::table& t, const std::string& leaf) {
        if (get(s)) t.insert(leaf, *get(s));
        else t.insert(leaf, word);
    };
    row.number = [get](const Scene& s) { return get(s); };
    row.applies = always;
    return row;
}

template <class Int, class Get>
Row integerRow(SceneKey key, Get get, bool (*applies)(const Scene&) = always) {
    key.type = SceneKeyType::integer;
    Row row{std::move(key)};
    row.paramOffset = paramOffsetOf(get);
    row.read = [get](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) {
        const std::int64_t v = p.integer(n, k);
        if constexpr (std::is_same_v<Int, int>) {
            if (v < -(1ll << 31) || v >= (1ll << 31)) p.fail(n.source(), k + " = " + std::to_string(v) + " is too large");
        }
        if constexpr (std::is_unsigned_v<Int>) {
            if (v < 0) p.fail(n.source(), k + " = " + std::to_string(v) + ": must be >= 0");
        }
        get(s) = static_cast<Int>(v);
    };
    row.write = [get](const Scene& s, toml::table& t, const std::string& leaf) { t.insert(leaf, static_cast<std::int64_t>(get(s))); };
    row.number = [get](const Scene& s) { return std::optional<double>(static_cast<double>(get(s))); };
    row.applies = applies;
    return row;
}

template <class Get>
Row booleanRow(SceneKey key, Get get) {
    key.type = SceneKeyType::boolean;
    Row row{std::move(key)};
    row.paramOffset = paramOffsetOf(get);
    row.read = [get](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) { get(s) = p.boolean(n, k); };
    row.write = [get](const Scene& s, toml::table& t, const std::string& leaf) { t.insert(leaf, get(s)); };
    return row;
}

template <class Enum, class Get>
Row choiceRow(SceneKey key, Get get, std::vector<std::pair<std::string, Enum>> options) {
    key.type = SceneKeyType::choice;
    for (const auto& [word, value] : options) key.choices.push_back(word);
    Row row{std::move(key)};
    row.paramOffset = paramOffsetOf(get);
    row.read = [get, options](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) {
        get(s) = p.choice<Enum>(n, k, options);
    };
    row.write = [get, options](const Scene& s, toml::table& t, const std::string& leaf) {
        for (const auto& [word, value] : options)
            if (value == get(s)) t.insert(leaf, word);
    };
    return row;
}

/// A number of one listed grain ([[grains.list]]), parsed by the grains.list row.
template <class Get>
Row grainRow(SceneKey key, Get get) {
    key.type = SceneKeyType::number;
    Row row{std::move(key)};
    row.grainField = get;
    static ExplicitGrain probe;
    row.grainOffset = reinterpret_cast<const char*>(&get(probe)) - reinterpret_cast<const char*>(&probe);
    return row;
}

const std::vector<Row>& rows() {
    static const std::vector<Row> table = [] {
        std::vector<Row> r;
        // Top level.
        {
            Row name{SceneKey{.name = "name", .type = SceneKeyType::string, .doc = "the scene's name, in outputs and the app"}};
            name.read = [](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext&) { s.params.name = p.string(n, k); };
            name.write = [](const Scene& s, toml::table& t, const std::string& leaf) { t.insert(leaf, s.params.name); };
            r.push_back(std::move(name));
            Row description{SceneKey{.name = "description", .type = SceneKeyType::string, .doc = "free text about the scene (not written back)"}};
            description.read = [](Parser& p, const toml::node& n, const std::string& k, Scene&, ParseContext&) { p.string(n, k); };
            r.push_back(std::move(description));
        }
        // [grains]
        r.push_back(integerRow<int>({.name = "grains.count", .range = GrainParams::countRange,
                                     .condition = "no grains.list", .doc = "number of grains of a prepared bed",
                                     .hint = "or list grains explicitly"},
                                    [](auto& s) -> auto& { return s.params.grains.count; }, noListedGrains));
        r.push_back(numberRow({.name = "grains.polydispersity", .range = GrainParams::polydispersityRange,
                               .doc = "p: diameters uniform in [d(1-p), d(1+p)] for a prepared bed; masses scale with area, mean mass 1 (listed grains: mean 1 over the list)",
                               .hint = "the paper uses 0.2"},
                              [](auto& s) -> auto& { return s.params.grains.polydispersity; }));
        {
            Row list{SceneKey{.name = "grains.list", .type = SceneKeyType::grainList,
                              .doc = "grains given by hand ([[grains.list]] tables); if present, no bed is prepared; masses scale with area, mean mass 1 over the listed grains"}};
            list.read = [](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext& context) {
                p.record(k, n);
                const auto* array = n.as_array();
                if (!array) p.fail(n.source(), k + " must be an array of tables ([[grains.list]]), not " + Parser::typeName(n));
                if (array->empty())
                    p.fail(n.source(), k + " is empty: list at least one grain ([[grains.list]] with x and y), or remove " + k +
                                           " to prepare a bed of grains.count grains");
                for (size_t i = 0; i < array->size(); ++i) {
                    const auto& entry = *array->get(i);
                    const std::string item = k + "[" + std::to_string(i) + "]";
                    ExplicitGrain g;
                    std::vector<std::pair<std::string, Parser::KeyParser>> keys;
                    for (const auto& row : rows())
                        if (row.grainField)
                            keys.emplace_back(leafOf(row.key.name), [&p, &g, field = row.grainField](auto& m, auto& kk) {
                                field(g) = p.number(m, kk);
                            });
                    p.section(p.table(entry, item), item, keys);
                    s.params.grains.explicitGrains.push_back(g);
                    context.grainNodes.push_back(&entry);
                }
            };
            list.write = [](const Scene& s, toml::table& t, const std::string& leaf) {
                if (s.params.grains.explicitGrains.empty()) return;
                toml::array array;
                for (auto g : s.params.grains.explicitGrains) {
                    toml::table entry;
                    for (const auto& row : rows())
                        if (row.grainField) entry.insert(leafOf(row.key.name), row.grainField(g));
                    array.push_back(std::move(entry));
                }
                t.insert(leaf, std::move(array));
            };
            list.paramOffset = paramOffsetOf([](auto& s) -> auto& { return s.params.grains.explicitGrains; });
            r.push_back(std::move(list));
        }
        r.push_back(grainRow({.name = "grains.list[].x", .unit = "d", .doc = "centre x of a listed grain"}, [](ExplicitGrain& g) -> double& { return g.x; }));
        r.push_back(grainRow({.name = "grains.list[].y", .unit = "d", .doc = "centre y of a listed grain"}, [](ExplicitGrain& g) -> double& { return g.y; }));
        r.push_back(grainRow({.name = "grains.list[].radius", .unit = "d", .range = ExplicitGrain::radiusRange, .doc = "radius of a listed grain"},
                             [](ExplicitGrain& g) -> double& { return g.radius; }));
        r.push_back(grainRow({.name = "grains.list[].vx", .unit = "sqrt(g d)", .doc = "initial velocity x"}, [](ExplicitGrain& g) -> double& { return g.vx; }));
        r.push_back(grainRow({.name = "grains.list[].vy", .unit = "sqrt(g d)", .doc = "initial velocity y"}, [](ExplicitGrain& g) -> double& { return g.vy; }));
        r.push_back(grainRow({.name = "grains.list[].spin", .unit = "sqrt(g/d)", .doc = "initial angular velocity, counter-clockwise"},
                             [](ExplicitGrain& g) -> double& { return g.spin; }));
        // [material]
        r.push_back(numberRow({.name = "material.stiffness", .unit = "m g/d", .range = MaterialParams::stiffnessRange, .doc = "k in F_n = 2 (k r / R) delta",
                               .hint = "the paper uses 1e4"},
                              [](auto& s) -> auto& { return s.params.material.stiffness; }));
        {
            Row restitution = optionalRow({.name = "material.restitution", .range = MaterialParams::restitutionRange,
                                           .doc = "e of two mean disks; eta is derived from it (0.8 when neither is given)"},
                                          [](auto& s) -> auto& { return s.params.material.restitution; });
            auto read = restitution.read;
            restitution.read = [read](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext& c) {
                read(p, n, k, s, c);
                c.restitution = &n;
            };
            r.push_back(std::move(restitution));
            Row eta = optionalRow({.name = "material.eta", .unit = "m sqrt(g/d)", .range = MaterialParams::etaRange,
                                   .doc = "literal damping eta of F_n (7.085 is the paper's printed value); not with restitution"},
                                  [](auto& s) -> auto& { return s.params.material.eta; });
            read = eta.read;
            eta.read = [read](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext& c) {
                read(p, n, k, s, c);
                c.eta = &n;
            };
            r.push_back(std::move(eta));
        }
        r.push_back(numberRow({.name = "material.friction", .range = MaterialParams::frictionRange, .doc = "microscopic friction coefficient mu",
                               .hint = "the paper uses mu = 0.3"},
                              [](auto& s) -> auto& { return s.params.material.friction; }));
        r.push_back(numberRow({.name = "material.tangential_damping", .unit = "m sqrt(g/d)", .range = MaterialParams::tangentialDampingRange,
                               .doc = "gamma_t of the regularized Coulomb law", .hint = "the paper uses gamma_t = 100"},
                              [](auto& s) -> auto& { return s.params.material.tangentialDamping; }));
        r.push_back(choiceRow<TangentialModel>({.name = "material.tangential_model", .doc = "how the tangential force is computed"},
                                               [](auto& s) -> auto& { return s.params.material.tangentialModel; },
                                               {{"regularized_coulomb", TangentialModel::regularizedCoulomb}, {"spring", TangentialModel::spring}}));
        r.push_back(numberRow({.name = "material.tangential_stiffness_ratio", .range = MaterialParams::tangentialStiffnessRatioRange,
                               .condition = "material.tangential_model = \"spring\"", .doc = "k_t / k_n of the spring model",
                               .hint = "0.5 is usual"},
                              [](auto& s) -> auto& { return s.params.material.tangentialStiffnessRatio; }, springModel));
        // [domain]
        r.push_back(numberRow({.name = "domain.length", .unit = "d", .range = DomainParams::lengthRange,
                               .doc = "periodic length L in x", .hint = "the paper uses 500"},
                              [](auto& s) -> auto& { return s.params.domain.length; }));
        r.push_back(numberRow({.name = "domain.gravity", .unit = "g", .range = DomainParams::gravityRange, .doc = "gravity; 0 for collision scenes",
                               .hint = "1 in these units"},
                              [](auto& s) -> auto& { return s.params.domain.gravity; }));
        r.push_back(choiceRow<FloorKind>({.name = "domain.floor", .doc = "what holds the bed from below"},
                                         [](auto& s) -> auto& { return s.params.domain.floor; },
                                         {{"frozen_grains", FloorKind::frozenGrains}, {"flat_wall", FloorKind::flatWall}, {"none", FloorKind::none}}));
        // [numerics]
        r.push_back(choiceRow<Integrator>({.name = "numerics.integrator",
                                           .doc = "how the motion is advanced: velocity_verlet (2nd order), symplectic_euler "
                                                  "(1st order, cheap), gear (5-value predictor-corrector, 4th order on smooth forces)",
                                           .hint = "gear has no spring-model path"},
                                          [](auto& s) -> auto& { return s.params.numerics.integrator; },
                                          {{"velocity_verlet", Integrator::velocityVerlet},
                                           {"symplectic_euler", Integrator::symplecticEuler},
                                           {"gear", Integrator::gear}}));
        r.push_back(choiceRow<Precision>({.name = "numerics.precision",
                                          .doc = "arithmetic of the pair kernel: double, or float (the contact law eight pairs "
                                                 "per AVX2 instruction, sixteen per AVX-512 instruction where the CPU has it; "
                                                 "the pair buffers hold its float results, positions and their differences, "
                                                 "the per-body sums and the ledger stay double; refused where a resting force "
                                                 "would be coarser than 1 % of the lightest grain's weight)",
                                          .hint = "furrow accuracy measures what float costs in accuracy"},
                                         [](auto& s) -> auto& { return s.params.numerics.precision; },
                                         {{"double", Precision::doublePrecision}, {"float", Precision::singlePrecision}}));
        r.push_back(numberRow({.name = "numerics.dt_over_tau", .range = NumericsParams::timeStepOverTauRange, .doc = "time step over the collision time tau = pi sqrt(m/(2k))",
                               .hint = "the paper uses about 0.01"},
                              [](auto& s) -> auto& { return s.params.numerics.timeStepOverTau; }));
        r.push_back(numberRow({.name = "numerics.skin", .unit = "d", .range = NumericsParams::skinRange, .doc = "Verlet-list skin"},
                              [](auto& s) -> auto& { return s.params.numerics.skin; }));
        r.push_back(integerRow<int>({.name = "numerics.sort_interval", .range = NumericsParams::sortIntervalRange, .doc = "spatial sort every this many list rebuilds",
                                     .hint = "0 disables sorting"},
                                    [](auto& s) -> auto& { return s.params.numerics.sortInterval; }));
        r.push_back(integerRow<int>({.name = "numerics.threads", .range = NumericsParams::threadsRange,
                                     .doc = "worker threads; results are bit-identical for any count"},
                                    [](auto& s) -> auto& { return s.params.numerics.threads; }));
        r.push_back(numberRow({.name = "numerics.max_overlap_fraction", .range = NumericsParams::maxOverlapFractionRange,
                               .doc = "blow-up guard: overlap / smaller radius beyond this stops the run"},
                              [](auto& s) -> auto& { return s.params.numerics.maxOverlapFraction; }));
        r.push_back(choiceRow<ActivityMode>({.name = "numerics.activity",
                                             .doc = "which grains are integrated: all, or adaptive (still grains fall asleep; "
                                                    "faster, stops the regularized-Coulomb creep of a static bed)"},
                                            [](auto& s) -> auto& { return s.params.numerics.activity; },
                                            {{"all", ActivityMode::all}, {"adaptive", ActivityMode::adaptive}}));
        r.push_back(numberRow({.name = "numerics.sleep_speed", .unit = "sqrt(g d)", .range = NumericsParams::sleepSpeedRange,
                               .condition = "numerics.activity = \"adaptive\"",
                               .doc = "a grain is quiet while sqrt(v^2 + (r w)^2) is below this"},
                              [](auto& s) -> auto& { return s.params.numerics.sleepSpeed; }, adaptiveActivity));
        r.push_back(numberRow({.name = "numerics.sleep_time", .unit = "sqrt(d/g)", .range = NumericsParams::sleepTimeRange,
                               .condition = "numerics.activity = \"adaptive\"",
                               .doc = "a grain falls asleep once it and its neighbours have been quiet this long"},
                              [](auto& s) -> auto& { return s.params.numerics.sleepTime; }, adaptiveActivity));
        r.push_back(numberRow({.name = "numerics.wake_speed", .unit = "sqrt(g d)", .range = NumericsParams::wakeSpeedRange,
                               .condition = "numerics.activity = \"adaptive\"",
                               .doc = "an awake grain touching a sleeping one faster than this wakes it (at least sleep_speed)"},
                              [](auto& s) -> auto& { return s.params.numerics.wakeSpeed; }, adaptiveActivity));
        r.push_back(numberRow({.name = "numerics.wake_acceleration", .unit = "g", .range = NumericsParams::wakeAccelerationRange,
                               .condition = "numerics.activity = \"adaptive\"",
                               .doc = "so does an awake grain whose net force per mass is above this"},
                              [](auto& s) -> auto& { return s.params.numerics.wakeAcceleration; }, adaptiveActivity));
        r.push_back(numberRow({.name = "numerics.wake_distance", .unit = "d", .range = NumericsParams::wakeDistanceRange,
                               .condition = "numerics.activity = \"adaptive\"",
                               .doc = "the blade wakes every grain whose surface comes this close to its own"},
                              [](auto& s) -> auto& { return s.params.numerics.wakeDistance; }, adaptiveActivity));
        // [preparation]
        r.push_back(integerRow<std::uint64_t>({.name = "preparation.seed", .range = atLeast(0), .doc = "random seed; same seed, same bed"},
                                              [](auto& s) -> auto& { return s.params.preparation.seed; }));
        r.push_back(numberRow({.name = "preparation.drop_packing_fraction", .range = PreparationParams::dropPackingFractionRange,
                               .doc = "packing fraction of the loose lattice the grains are dropped from"},
                              [](auto& s) -> auto& { return s.params.preparation.dropPackingFraction; }));
        r.push_back(numberRow({.name = "preparation.drop_speed", .unit = "sqrt(g d)", .range = PreparationParams::dropSpeedRange, .doc = "magnitude of the random initial velocities"},
                              [](auto& s) -> auto& { return s.params.preparation.dropSpeed; }));
        r.push_back(numberRow({.name = "preparation.settled_kinetic_energy", .unit = "m g d", .range = PreparationParams::settledKineticEnergyRange,
                               .doc = "settled when the mean kinetic energy per grain is below this"},
                              [](auto& s) -> auto& { return s.params.preparation.settledKineticEnergy; }));
        r.push_back(numberRow({.name = "preparation.max_settle_time", .unit = "sqrt(d/g)", .range = PreparationParams::maxSettleTimeRange, .doc = "give up settling after this"},
                              [](auto& s) -> auto& { return s.params.preparation.maxSettleTime; }));
        // [plow]
        r.push_back(booleanRow({.name = "plow.enabled", .doc = "whether the scene has a plow"}, [](auto& s) -> auto& { return s.params.plow.enabled; }));
        r.push_back(numberRow({.name = "plow.length", .unit = "d", .range = PlowParams::bladeLengthRange, .condition = "plow.enabled",
                               .doc = "blade length L_b, tip to upper edge (shorter than domain.length / 2)"},
                              [](auto& s) -> auto& { return s.params.plow.bladeLength; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.angle", .unit = "degrees", .range = PlowParams::angleOfAttackRange, .condition = "plow.enabled",
                               .doc = "angle of attack alpha to the horizontal", .hint = "90 is a vertical blade"},
                              [](auto& s) -> auto& { return s.params.plow.angleOfAttack; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.disk_diameter", .unit = "d", .range = PlowParams::diskDiameterRange, .condition = "plow.enabled",
                               .doc = "diameter of the fused blade disks", .hint = "the paper uses 0.1"},
                              [](auto& s) -> auto& { return s.params.plow.diskDiameter; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.disk_spacing", .range = PlowParams::diskSpacingFractionRange, .condition = "plow.enabled",
                               .doc = "centre spacing of the blade disks over their diameter", .hint = "fused disks overlap"},
                              [](auto& s) -> auto& { return s.params.plow.diskSpacingFraction; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.speed", .unit = "sqrt(g d)", .range = PlowParams::speedRange, .condition = "plow.enabled",
                               .doc = "constant horizontal speed v"},
                              [](auto& s) -> auto& { return s.params.plow.speed; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.tip_depth", .unit = "d", .range = PlowParams::tipDepthRange, .condition = "plow.enabled",
                               .doc = "target tip height below the measured bed surface"},
                              [](auto& s) -> auto& { return s.params.plow.tipDepth; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.start_clearance", .unit = "d", .doc = "the tip starts this far above the surface"},
                              [](auto& s) -> auto& { return s.params.plow.startClearance; }));
        r.push_back(numberRow({.name = "plow.lowering_speed", .unit = "sqrt(g d)", .range = PlowParams::loweringSpeedRange, .condition = "plow.enabled",
                               .doc = "vertical speed while lowering"},
                              [](auto& s) -> auto& { return s.params.plow.loweringSpeed; }, plowEnabled));
        r.push_back(numberRow({.name = "plow.start_x", .unit = "d", .doc = "initial tip x"}, [](auto& s) -> auto& { return s.params.plow.startX; }));
        r.push_back(choiceRow<PlowMode>({.name = "plow.mode",
                                         .doc = "the vertical motion at depth: fixed (held), oscillating (imposed sine), free (a blade of mass M_p under gravity and the grains' lift)"},
                                        [](auto& s) -> auto& { return s.params.plow.mode; },
                                        {{"fixed", PlowMode::fixed}, {"oscillating", PlowMode::oscillating}, {"free", PlowMode::free}}));
        r.push_back(numberRow({.name = "plow.amplitude", .unit = "d", .range = PlowParams::amplitudeRange, .condition = "plow.mode = \"oscillating\"",
                               .doc = "A of the tip height y_hold + A sin(2 pi f t) after reaching the depth"},
                              [](auto& s) -> auto& { return s.params.plow.amplitude; }, oscillatingPlow));
        r.push_back(numberRow({.name = "plow.frequency", .unit = "sqrt(g/d)", .range = PlowParams::frequencyRange, .condition = "plow.mode = \"oscillating\"",
                               .doc = "f of the oscillation, cycles per unit time sqrt(d/g)"},
                              [](auto& s) -> auto& { return s.params.plow.frequency; }, oscillatingPlow));
        r.push_back(numberRow({.name = "plow.blade_mass", .unit = "m", .range = PlowParams::bladeMassRange, .condition = "plow.mode = \"free\"",
                               .doc = "M_p, the free blade's mass in its vertical motion, in mean grain masses"},
                              [](auto& s) -> auto& { return s.params.plow.bladeMass; }, freePlow));
        r.push_back(numberRow({.name = "plow.spring_stiffness", .unit = "m g/d", .range = PlowParams::springStiffnessRange, .condition = "plow.mode = \"free\"",
                               .doc = "k_p of a spring pulling the free blade's tip to the hold height (0: none)"},
                              [](auto& s) -> auto& { return s.params.plow.springStiffness; }, freePlow));
        r.push_back(numberRow({.name = "plow.spring_damping", .unit = "m sqrt(g/d)", .range = PlowParams::springDampingRange, .condition = "plow.mode = \"free\"",
                               .doc = "c_p of a damper on the free blade's vertical velocity (0: none)"},
                              [](auto& s) -> auto& { return s.params.plow.springDamping; }, freePlow));
        r.push_back(optionalRow({.name = "plow.hold_time", .unit = "sqrt(d/g)", .range = above(0),
                                 .doc = "if set, stop the run this long after the tip reaches its depth"},
                                [](auto& s) -> auto& { return s.run.holdTime; }));
        // [measurement]
        r.push_back(numberRow({.name = "measurement.profile_bin_width", .unit = "d", .range = MeasurementParams::profileBinWidthRange, .doc = "column width of the surface profile"},
                              [](auto& s) -> auto& { return s.params.measurement.profileBinWidth; }));
        r.push_back(integerRow<int>({.name = "measurement.profile_interval", .unit = "steps", .range = MeasurementParams::profileIntervalRange,
                                     .doc = "refresh the surface profile every this many steps"},
                                    [](auto& s) -> auto& { return s.params.measurement.profileInterval; }));
        r.push_back(numberRow({.name = "measurement.avalanche_angle", .unit = "degrees", .range = MeasurementParams::defaultAvalancheAngleRange,
                               .doc = "slip-face angle theta used until one is measured"},
                              [](auto& s) -> auto& { return s.params.measurement.defaultAvalancheAngle; }));
        r.push_back(numberRow({.name = "measurement.contact_gap_tolerance", .unit = "d", .doc = "largest gap in blade contacts still counted in l"},
                              [](auto& s) -> auto& { return s.params.measurement.contactGapTolerance; }));
        // [run]
        r.push_back(numberRow({.name = "run.total_time", .unit = "sqrt(d/g)", .range = above(0),
                               .doc = "simulated time after the plow is placed (at most 1e12 steps)"},
                              [](auto& s) -> auto& { return s.run.totalTime; }));
        r.push_back(integerRow<std::int64_t>({.name = "run.sample_interval", .unit = "steps", .range = atLeast(1), .doc = "one timeseries row every this many steps"},
                                             [](auto& s) -> auto& { return s.run.sampleInterval; }));
        r.push_back(integerRow<std::int64_t>({.name = "run.checkpoint_interval", .unit = "steps", .range = atLeast(0),
                                              .doc = "checkpoint every this many steps", .hint = "0: only at the end"},
                                             [](auto& s) -> auto& { return s.run.checkpointInterval; }));
        r.push_back(integerRow<std::int64_t>({.name = "run.snapshot_interval", .unit = "steps", .range = atLeast(0),
                                              .doc = "VTP particle snapshot every this many steps", .hint = "0: none"},
                                             [](auto& s) -> auto& { return s.run.snapshotInterval; }));
        r.push_back(numberOrWordRow({.name = "run.steady_state_start", .unit = "sqrt(d/g)", .range = atLeast(0),
                                     .doc = "start of the averaging window; \"auto\" detects it", .choices = {"auto"}},
                                    [](auto& s) -> auto& { return s.run.steadyStateStart; }));
        r.push_back(optionalRow({.name = "run.steady_state_end", .unit = "sqrt(d/g)", .range = atLeast(0),
                                 .doc = "end of the averaging window; unset: the end of the run"},
                                [](auto& s) -> auto& { return s.run.steadyStateEnd; }));
        r.push_back(integerRow<int>({.name = "run.error_blocks", .range = between(2, 1000, false, false), .doc = "blocks for block-averaged error bars"},
                                    [](auto& s) -> auto& { return s.run.errorBlocks; }));
        r.push_back(numberRow({.name = "run.ripple_smoothing", .unit = "d", .range = atLeast(0),
                               .doc = "Gaussian width the lap profiles (surface.csv) are smoothed with before summary.json's ripples; 0: raw column tops"},
                              [](auto& s) -> auto& { return s.run.rippleSmoothing; }));
        // [bed]
        {
            Row file{SceneKey{.name = "bed.file", .type = SceneKeyType::path,
                              .doc = "a bed saved by furrow prepare, loaded instead of preparing one (relative to the scene file)"}};
            file.read = [](Parser& p, const toml::node& n, const std::string& k, Scene& s, ParseContext& c) {
                std::filesystem::path path(p.string(n, k));
                if (path.is_relative()) path = std::filesystem::path(c.baseDir) / path;
                s.run.bedFile = path.lexically_normal().string();
            };
            file.write = [](const Scene& s, toml::table& t, const std::string& leaf) {
                if (!s.run.bedFile.empty()) t.insert(leaf, std::filesystem::absolute(s.run.bedFile).lexically_normal().string());
            };
            r.push_back(std::move(file));
        }
        // [fields] (a [fields] section turns them on unless it says enabled = false)
        auto fieldsOnly = [](Row row) {
            auto write = row.write;
            row.write = [write](const Scene& s, toml::table& t, const std::string& leaf) {
                if (s.run.fields.enabled) write(s, t, leaf);
            };
            if (!row.applies) row.applies = fieldsEnabled;
            else row.applies = fieldsEnabled;
            return row;
        };
        r.push_back(fieldsOnly(booleanRow({.name = "fields.enabled", .doc = "write coarse-grained fields (on when [fields] is present)"},
                                          [](auto& s) -> auto& { return s.run.fields.enabled; })));
        r.push_back(fieldsOnly(choiceRow<CoarseGrainFrame>({.name = "fields.frame", .doc = "plow frame (relative to the tip and its velocity) or lab frame"},
                                                           [](auto& s) -> auto& { return s.run.fields.frame; },
                                                           {{"plow", CoarseGrainFrame::plow}, {"lab", CoarseGrainFrame::lab}})));
        r.push_back(fieldsOnly(choiceRow<CoarseGrainKernel>({.name = "fields.kernel", .doc = "coarse-graining kernel"},
                                                            [](auto& s) -> auto& { return s.run.fields.kernel; },
                                                            {{"gaussian", CoarseGrainKernel::gaussian}, {"lucy", CoarseGrainKernel::lucy}})));
        r.push_back(fieldsOnly(numberRow({.name = "fields.width", .unit = "d", .range = above(0), .doc = "Gaussian standard deviation / Lucy support radius"},
                                         [](auto& s) -> auto& { return s.run.fields.width; })));
        r.push_back(fieldsOnly(numberRow({.name = "fields.cell_size", .unit = "d", .range = above(0), .doc = "grid cell size (at most 4 million cells)"},
                                         [](auto& s) -> auto& { return s.run.fields.cellSize; })));
        r.push_back(fieldsOnly(numberRow({.name = "fields.x_min", .unit = "d", .doc = "grid's left edge (plow frame: from the tip)"},
                                         [](auto& s) -> auto& { return s.run.fields.xMin; })));
        r.push_back(fieldsOnly(numberRow({.name = "fields.x_max", .unit = "d", .doc = "grid's right edge"}, [](auto& s) -> auto& { return s.run.fields.xMax; })));
        r.push_back(fieldsOnly(numberRow({.name = "fields.y_min", .unit = "d", .doc = "grid's bottom (plow frame: from the tip's held height)"},
                                         [](auto& s) -> auto& { return s.run.fields.yMin; })));
        r.push_back(fieldsOnly(numberRow({.name = "fields.y_max", .unit = "d", .doc = "grid's top"}, [](auto& s) -> auto& { return s.run.fields.yMax; })));
        r.push_back(fieldsOnly(integerRow<std::int64_t>({.name = "fields.sample_interval", .unit = "steps", .range = atLeast(1), .doc = "steps between samples"},
                                                        [](auto& s) -> auto& { return s.run.fields.sampleInterval; })));
        r.push_back(fieldsOnly(numberOrWordRow({.name = "fields.start", .unit = "sqrt(d/g)", .range = atLeast(0),
                                                .doc = "time of the first sample; \"steady\": the steady-state window", .choices = {"steady"}},
                                               [](auto& s) -> auto& { return s.run.fields.start; })));
        // Defaults, as the writer writes them (fields keys with the fields on).
        auto valueText = [](const toml::node& node) -> std::string {
            if (const auto* v = node.as_floating_point()) {
                char text[32];
                std::snprintf(text, sizeof text, "%.12g", v->get());
                std::string out = text;
                if (out.find_first_of(".e") == std::string::npos) out += ".0";
                return out;
            }
            if (const auto* v = node.as_integer()) return std::to_string(v->get());
            if (const auto* v = node.as_boolean()) return v->get() ? "true" : "false";
            if (const auto* v = node.as_string()) return "\"" + v->get() + "\"";
            return "";
        };
        Scene defaults;
        for (auto& row : r) {
            toml::table t;
            defaults.run.fields.enabled = row.key.name.rfind("fields.", 0) == 0 && row.key.name != "fields.enabled";
            if (row.write) row.write(defaults, t, "v");
            if (const auto* node = t.get("v")) row.key.defaultText = valueText(*node);
            else if (row.key.name == "fields.enabled") row.key.defaultText = "false";
            else if (row.key.name == "material.restitution") row.key.defaultText = "unset (0.8 when eta is unset too)";
            else if (row.key.type == SceneKeyType::grainList) row.key.defaultText = "none (a prepared bed)";
            else if (row.key.name == "grains.list[].radius") row.key.defaultText = "0.5";
            else if (row.key.name.rfind("grains.list[]", 0) == 0) row.key.defaultText = "0.0";
            else if (row.key.name == "description" || row.key.name == "bed.file") row.key.defaultText = "none";
            else row.key.defaultText = "unset";
        }
        return r;
    }();
    return table;
}
#pragma GCC diagnostic pop

std::string formatNumber(double value, SceneKeyType type) {
    std::ostringstream out;
    if (type == SceneKeyType::integer && std::fabs(value) < 9e15) out << static_cast<long long>(value);
    else out << value;
    return out.str();
}

/// "must be in (0, 180) degrees (90 is a vertical blade)"
std::string rangeRule(const SceneKey& key) {
    if (key.unit == "steps" && key.range.hasMin() && !key.range.hasMax() && !key.range.minOpen)
        return "must be at least " + formatNumber(key.range.min, SceneKeyType::integer) + (key.range.min == 1 ? " step" : " steps") +
               (key.hint.empty() ? "" : " (" + key.hint + ")");
    std::string rule = "must be " + key.range.text();
    if (!key.unit.empty() && key.unit != "steps" && (key.range.hasMin() || key.range.hasMax())) rule += " " + key.unit;
    if (key.unit == "steps") rule += " steps";
    if (!key.hint.empty()) rule += " (" + key.hint + ")";
    return rule;
}

/// A message at a key's line (or naming the --set that gave it, or saying it is the default).
[[noreturn]] void failAtKey(const Scene& scene, const std::string& key, const std::string& message) {
    const auto it = scene.keyLines.find(key);
    if (it == scene.keyLines.end()) throw SceneFileError(scene.sourceName + ": " + message + " (the default value; set it in the scene)");
    if (it->second < 0) throw SceneFileError(scene.sourceName + ": --set " + key + ": " + message);
    throw SceneFileError(scene.sourceName + ":" + std::to_string(it->second) + ": " + message);
}

/// Every row's range, where it applies: the messages the engine's validateScene would give, worded
/// from the table, with the key's line.
void checkRanges(const Scene& scene) {
    for (const auto& row : rows()) {
        if (!row.number || !row.applies || !row.applies(scene)) continue;
        const auto value = row.number(scene);
        if (value && !row.key.range.contains(*value))
            failAtKey(scene, row.key.name, row.key.name + " = " + formatNumber(*value, row.key.type) + ": " + rangeRule(row.key));
    }
    const auto& list = scene.params.grains.explicitGrains;
    for (size_t i = 0; i < list.size(); ++i)
        for (const auto& row : rows()) {
            if (!row.grainField) continue;
            ExplicitGrain g = list[i];
            const double value = row.grainField(g);
            const std::string key = "grains.list[" + std::to_string(i) + "]." + leafOf(row.key.name);
            if (!row.key.range.contains(value))
                failAtKey(scene, key, key + " = " + formatNumber(value, row.key.type) + ": " + rangeRule(row.key));
        }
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
    guardTomlText(text, sourceName);  // the packaged toml++'s faults (io/toml_guard.h)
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
    ParseContext context;
    context.baseDir = baseDir;
    const auto& table = rows();
    auto rowNamed = [&](const std::string& name) -> const Row* {
        for (const auto& row : table)
            if (row.key.name == name && row.read) return &row;
        return nullptr;
    };
    // The top level: its keys (name, description) and the sections, in the table's order.
    std::vector<std::string> topNames;
    for (const auto& row : table) {
        const std::string top = row.key.name.substr(0, row.key.name.find('.'));
        if (std::find(topNames.begin(), topNames.end(), top) == topNames.end()) topNames.push_back(top);
    }
    for (auto&& [key, node] : root) {
        const std::string k(key.str());
        if (std::find(topNames.begin(), topNames.end(), k) == topNames.end())
            p.fail(key.source(), "unknown key " + k + "; did you mean " + nearest(k, topNames) + "?");
        if (const Row* row = rowNamed(k)) {
            row->read(p, node, k, scene, context);
            continue;
        }
        const toml::table& section = p.table(node, k);
        if (k == "fields") {
            run.fields.enabled = true;  // a [fields] section turns them on unless it says enabled = false
            context.fields = &node;
        }
        std::vector<std::string> leaves;
        for (const auto& row : table)
            if (row.read && row.key.name.rfind(k + ".", 0) == 0) leaves.push_back(row.key.name.substr(k.size() + 1));
        for (auto&& [subKey, subNode] : section) {
            const std::string dotted = k + "." + std::string(subKey.str());
            const Row* row = rowNamed(dotted);
            if (!row) p.fail(subKey.source(), "unknown key " + dotted + "; did you mean " + k + "." + nearest(std::string(subKey.str()), leaves) + "?");
            row->read(p, subNode, dotted, scene, context);
        }
    }
    const toml::node* etaNode = context.eta;
    const toml::node* restitutionNode = context.restitution;
    const toml::node* fieldsNode = context.fields;
    const auto& grainNodes = context.grainNodes;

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

    // Overlapping explicit grains start with a violent force: refuse them here, with their lines;
    // a grain that overlaps the flat wall (y = 0) too.
    const auto& list = s.grains.explicitGrains;
    if (s.domain.floor == FloorKind::flatWall)
        for (size_t i = 0; i < list.size(); ++i)
            if (list[i].y < list[i].radius * 0.99) {  // 1 %: a grain resting under its weight sinks ~1e-4 r
                std::ostringstream message;
                message << "grains.list[" << i << "].y = " << list[i].y << ": the grain overlaps the flat wall by "
                        << list[i].radius - list[i].y << " d; raise y to at least its radius " << list[i].radius;
                p.fail(grainNodes[i]->source(), message.str());
            }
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
    checkRanges(scene);
    return scene;
}

Scene loadSceneFile(const std::string& path, const std::vector<std::string>& overrides) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw SceneFileError(path + ": cannot open scene file");
    std::ostringstream text;
    text << in.rdbuf();
    const std::string bytes = text.str();
    // A state (a prepared bed, a checkpoint) or another binary file given for a scene: say so, not the
    // TOML parser's complaint about its first byte.
    if (hasStateFileMagic(bytes))
        throw SceneFileError(path + ": this is a furrow state file (a prepared bed or a checkpoint), not a scene; give a "
                                    "scene file (TOML, e.g. assets/scenes/default.toml): a scene starts from a state with "
                                    "bed.file = \"" + path + "\", and `furrow run --resume FOLDER` continues a stopped run");
    if (bytes.find('\0') != std::string::npos)
        throw SceneFileError(path + ": not a text file (it holds NUL bytes); give a scene file (TOML, e.g. "
                                    "assets/scenes/default.toml)");
    const auto base = std::filesystem::path(path).parent_path();
    return parseScene(bytes, path, base.empty() ? "." : base.string(), overrides);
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

std::string sceneErrorText(const Scene& scene, const ParameterError& error) {
    // The error names an engine parameter: say it by its key, at the key's line (or the listed
    // grain's, or the list's).
    const std::string field = sceneKeyOf(error.field());
    if (field.empty()) return scene.sourceName + ": " + error.what();
    const std::string message = sceneMessage(error, scene.params);
    int line = 0;
    for (std::string key = field; !key.empty(); key = key.substr(0, std::min(key.find_last_of(".["), key.size()))) {
        if (auto it = scene.keyLines.find(key); it != scene.keyLines.end()) {
            line = it->second;
            break;
        }
        if (key.find_last_of(".[") == std::string::npos) break;
    }
    if (line < 0) return scene.sourceName + ": --set " + field + ": " + message;
    return scene.sourceName + (line > 0 ? ":" + std::to_string(line) : "") + ": " + message +
           (line > 0 ? "" : " (the default value; set it in the scene)");
}

const char* integratorLabel(Integrator integrator) {
    switch (integrator) {
        case Integrator::velocityVerlet: return "velocity-Verlet";
        case Integrator::symplecticEuler: return "symplectic-Euler";
        case Integrator::gear: return "Gear predictor-corrector";
    }
    return "integrator";
}

Model checkScene(const Scene& scene, bool allowUnstable) {
    Model model;
    try {
        model = makeModel(scene.params);
    } catch (const ParameterError& error) {
        throw SceneFileError(sceneErrorText(scene, error));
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
    if (!allowUnstable && model.timeStep >= model.stability.stableTimeStep) {
        std::ostringstream out;
        out << scene.sourceName;
        if (auto it = scene.keyLines.find("numerics.dt_over_tau"); it != scene.keyLines.end()) out << ":" << it->second;
        out << ": numerics.dt_over_tau = " << scene.params.numerics.timeStepOverTau
            << " is past the " << integratorLabel(scene.params.numerics.integrator) << " stability limit dt/tau < " << model.stability.stableTimeStep / model.tau
            << " (set by the " << model.stability.stiffestPair << "); lower it (0.01 is the paper's) or pass --allow-unstable";
        throw SceneFileError(out.str());
    }
    if (!allowUnstable && model.timeStep >= model.stability.energyBoundedTimeStep) {
        std::ostringstream out;
        out << scene.sourceName;
        if (auto it = scene.keyLines.find("numerics.dt_over_tau"); it != scene.keyLines.end()) out << ":" << it->second;
        out << ": numerics.dt_over_tau = " << scene.params.numerics.timeStepOverTau
            << " lets a collision gain energy: with " << integratorLabel(scene.params.numerics.integrator)
            << " a " << model.stability.energyBoundedPair << " stays energy-bounded only for dt/tau < "
            << model.stability.energyBoundedTimeStep / model.tau << "; lower it (0.01 is the paper's) or pass --allow-unstable";
        throw SceneFileError(out.str());
    }
    return model;
}

namespace {

toml::table sceneTable(const Scene& scene) {
    toml::table root;
    for (const auto& row : rows()) {
        if (!row.write) continue;
        const auto dot = row.key.name.find('.');
        if (dot == std::string::npos) {
            row.write(scene, root, row.key.name);
            continue;
        }
        const std::string section = row.key.name.substr(0, dot);
        toml::table values;
        row.write(scene, values, row.key.name.substr(dot + 1));
        if (values.empty()) continue;  // an unset optional, an empty [bed], fields off
        if (!root.contains(section)) root.insert(section, toml::table{});
        for (auto&& [k, v] : values) root[section].as_table()->insert(k, v);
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

namespace furrow {

std::string sceneKeyOf(const ParamField& field) {
    if (!field.known()) return "";
    for (const auto& row : rows()) {
        if (field.grain >= 0 && row.grainField && row.grainOffset == field.offset)
            return "grains.list[" + std::to_string(field.grain) + "]." + leafOf(row.key.name);
        if (field.grain < 0 && row.paramOffset == field.offset) return row.key.name;
    }
    return field.grain >= 0 ? "grains.list[" + std::to_string(field.grain) + "]" : "";
}

std::string sceneMessage(const ParameterError& error, const SceneParams& params) {
    const ParamField field = error.field();
    const std::string key = sceneKeyOf(field);
    if (key.empty()) return error.what();
    std::string value;
    for (const auto& row : rows()) {
        if (field.grain >= 0 && row.grainField && row.grainOffset == field.offset &&
            static_cast<size_t>(field.grain) < params.grains.explicitGrains.size()) {
            ExplicitGrain grain = params.grains.explicitGrains[static_cast<size_t>(field.grain)];
            value = formatNumber(row.grainField(grain), row.key.type);
        } else if (field.grain < 0 && row.paramOffset == field.offset && row.number) {
            Scene scene;
            scene.params = params;
            if (const auto number = row.number(scene)) value = formatNumber(*number, row.key.type);
        }
    }
    return key + (value.empty() ? "" : " = " + value) + ": " + error.rule();
}

const std::vector<SceneKey>& sceneKeys() {
    static const std::vector<SceneKey> keys = [] {
        std::vector<SceneKey> out;
        for (const auto& row : rows()) out.push_back(row.key);
        return out;
    }();
    return keys;
}

const SceneKey* findSceneKey(std::string_view dotted) {
    // "grains.list[3].x" is the row "grains.list[].x".
    std::string name(dotted);
    if (const auto open = name.find('['); open != std::string::npos)
        if (const auto close = name.find(']', open); close != std::string::npos) name.erase(open + 1, close - open - 1);
    for (const auto& key : sceneKeys())
        if (key.name == name) return &key;
    return nullptr;
}

void setSceneNumber(Scene& scene, std::string_view dotted, double value) {
    const std::string name(dotted);
    for (const auto& row : rows()) {
        if (row.key.name != name || !row.read) continue;
        Parser p{scene, scene.sourceName};
        ParseContext context;
        if (row.key.type == SceneKeyType::integer) {
            if (!(std::fabs(value) < 9.2e18) || value != std::floor(value))
                throw SceneFileError(scene.sourceName + ": " + name + " = " + std::to_string(value) + " is not an integer");
            row.read(p, toml::value<std::int64_t>(static_cast<std::int64_t>(value)), name, scene, context);
        } else if (row.key.type == SceneKeyType::number || row.key.type == SceneKeyType::numberOrWord) {
            row.read(p, toml::value<double>(value), name, scene, context);
        } else {
            break;
        }
        return;
    }
    throw SceneFileError(scene.sourceName + ": " + name + " is not a numeric scene key");
}

std::string sceneKeysMarkdown() {
    std::ostringstream out;
    out << "# Scene keys\n\n"
        << "Every key of a furrow scene file (TOML), generated from the schema in io/scene_file.cpp by\n"
        << "`furrow keys > docs/SCENE_KEYS.md` (a test checks that this file is up to date). Units: grain diameter d,\n"
        << "mean grain mass m, time sqrt(d/g) (docs/MODEL.md). A range is checked when its condition holds;\n"
        << "a value outside it is refused with the file, the line and the range. `--set KEY=VALUE` takes the\n"
        << "same keys.\n";
    std::string section = "-";
    for (const auto& key : sceneKeys()) {
        const auto dot = key.name.find('.');
        const std::string here = dot == std::string::npos ? "" : key.name.substr(0, key.name.find_first_of(".[", 0));
        if (here != section) {
            section = here;
            out << "\n## " << (section.empty() ? "Top level" : "[" + section + "]") << "\n\n"
                << "| key | type | unit | range | default | what it is |\n|---|---|---|---|---|---|\n";
        }
        std::string type;
        switch (key.type) {
            case SceneKeyType::number: type = "number"; break;
            case SceneKeyType::integer: type = "integer"; break;
            case SceneKeyType::boolean: type = "boolean"; break;
            case SceneKeyType::string: type = "string"; break;
            case SceneKeyType::path: type = "path"; break;
            case SceneKeyType::grainList: type = "array of tables"; break;
            case SceneKeyType::choice:
            case SceneKeyType::numberOrWord: {
                type = key.type == SceneKeyType::choice ? "" : "number or ";
                for (size_t i = 0; i < key.choices.size(); ++i) type += (i ? ", " : "") + ("`\"" + key.choices[i] + "\"`");
                break;
            }
        }
        std::string range;
        if (key.type == SceneKeyType::number || key.type == SceneKeyType::integer || key.type == SceneKeyType::numberOrWord) {
            range = key.range.text();
            if (!key.condition.empty()) range += " (when " + key.condition + ")";
        }
        std::string doc = key.doc;
        if (!key.hint.empty()) doc += "; " + key.hint;
        auto cell = [](std::string text) {
            for (size_t at = 0; (at = text.find('|', at)) != std::string::npos; at += 2) text.replace(at, 1, "\\|");
            return text;
        };
        out << "| `" << key.name << "` | " << cell(type) << " | " << cell(key.unit) << " | " << cell(range) << " | `"
            << cell(key.defaultText) << "` | " << cell(doc) << " |\n";
    }
    return out.str();
}

}  // namespace furrow
