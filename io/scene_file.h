// furrow — scene files (TOML): every parameter of MODEL.md, the run protocol and the outputs.
//
// A scene file has the sections [grains] [material] [domain] [numerics] [preparation] [plow]
// [measurement] [run] [bed] (and [fields], reserved for the coarse-graining outputs). Keys are
// snake_case and match the names the engine's ParameterError messages use (material.stiffness, ...).
// Every error names the file and the line, and an unknown key comes with the nearest valid one.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "furrow/params.h"
#include "furrow/world.h"

namespace furrow {

/// A scene file that cannot be used: "FILE:LINE: reason" (one line).
class SceneFileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The run protocol and the outputs (the engine does not see these).
struct RunParams {
    double totalTime = 60.0;               ///< simulated time after the plow is placed (unit: sqrt(d / g))
    std::optional<double> holdTime;        ///< if set, stop this long after the plow reaches its depth (unit: sqrt(d / g))
    std::int64_t sampleInterval = 20;      ///< one timeseries row every this many steps
    std::int64_t checkpointInterval = 50000;  ///< checkpoint every this many steps (0: only at the end)
    std::int64_t snapshotInterval = 0;     ///< VTP particle snapshot every this many steps (0: none)
    std::optional<double> steadyStateStart;  ///< start of the averaging window; unset = detected ("auto") (unit: sqrt(d / g))
    std::optional<double> steadyStateEnd;    ///< end of the window; unset = end of the run (unit: sqrt(d / g))
    int errorBlocks = 10;                  ///< blocks for block-averaged error bars
    std::string bedFile;                   ///< saved bed to load instead of preparing (resolved path; empty: prepare)
    std::string fieldsSection;             ///< the [fields] table as TOML text, for the coarse-graining hook
};

/// A parsed scene: the engine's parameters, the run protocol, and where each key came from.
struct Scene {
    SceneParams params;
    RunParams run;
    std::string sourceName;                ///< file name used in error messages
    std::map<std::string, int> keyLines;   ///< dotted key ("plow.angle", "grains.list[2].x") -> line
};

/// Parses scene text; throws SceneFileError (malformed TOML, unknown key, wrong type, both eta and
/// restitution, overlapping explicit grains, out-of-range values as the engine defines them).
/// baseDir resolves a relative [bed] file.
Scene parseScene(const std::string& text, const std::string& sourceName, const std::string& baseDir = ".");
/// Reads and parses a scene file.
Scene loadSceneFile(const std::string& path);

/// Builds the model and refuses a time step past the stability limit unless allowUnstable.
/// ParameterErrors become SceneFileErrors with the line of the offending key.
Model checkScene(const Scene& scene, bool allowUnstable);

/// The scene as TOML text (every parameter, defaults included): parseScene(sceneToToml(s)) == s.
std::string sceneToToml(const Scene& scene);
/// The same, as a JSON object (for summary.json).
std::string sceneToJson(const Scene& scene);


/// Levenshtein distance (for "did you mean").
int editDistance(const std::string& a, const std::string& b);

}  // namespace furrow
