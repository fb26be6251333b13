// furrow — scene files (TOML): every parameter of MODEL.md, the run protocol and the outputs.
//
// A scene file has the sections [grains] [material] [domain] [numerics] [preparation] [plow]
// [measurement] [run] [bed] [fields]. Keys are
// snake_case and match the names the engine's ParameterError messages use (material.stiffness, ...).
// Every error names the file and the line, and an unknown key comes with the nearest valid one.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "furrow/coarse_grain.h"
#include "furrow/params.h"
#include "furrow/world.h"

namespace furrow {

/// A scene file that cannot be used: "FILE:LINE: reason" (one line).
class SceneFileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The coarse-grained fields written by a run ([fields]; io/field_output.h, MODEL.md "Measurements").
/// Plow frame: x relative to the plow tip, y relative to the tip's held height (bed surface - tip_depth),
/// velocities relative to the plow. Lab frame: absolute x and y, lab velocities.
struct FieldsParams {
    bool enabled = false;
    CoarseGrainFrame frame = CoarseGrainFrame::plow;
    CoarseGrainKernel kernel = CoarseGrainKernel::gaussian;
    double width = 1.0;                    ///< Gaussian standard deviation / Lucy support radius (unit: d)
    double cellSize = 0.5;                 ///< (unit: d)
    double xMin = -10, xMax = 40;          ///< grid extent in x (unit: d; plow frame: from the tip)
    double yMin = -10, yMax = 20;          ///< grid extent in y (unit: d; plow frame: from the tip's held height)
    std::int64_t sampleInterval = 500;     ///< steps between samples
    std::optional<double> start;           ///< time of the first sample; unset = "steady" (the steady-state window)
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
    double rippleSmoothing = 0.0;          ///< Gaussian width the lap profiles are smoothed with before the ripple analysis; 0: the column tops as they are (unit: d)
    std::string bedFile;                   ///< saved bed to load instead of preparing (resolved path; empty: prepare)
    FieldsParams fields;                   ///< [fields]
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
/// baseDir resolves a relative [bed] file. overrides are "KEY=VALUE" with a dotted key and a TOML value
/// ("run.total_time=5", "fields.frame=\"lab\"", a bare word is taken as a string), applied over the
/// file and checked like it (errors name the override).
Scene parseScene(const std::string& text, const std::string& sourceName, const std::string& baseDir = ".",
                 const std::vector<std::string>& overrides = {});
/// Reads and parses a scene file (with overrides as for parseScene).
Scene loadSceneFile(const std::string& path, const std::vector<std::string>& overrides = {});

/// The fields grid of a scene in the CoarseGrainer's terms; plowTipHeldY is the tip's held height
/// (plow frame) and is ignored in the lab frame.
CoarseGrainSettings fieldGrid(const FieldsParams& fields, double plowTipHeldY);

/// Most steps a run may take (run.total_time / dt): the step counter and the time stay exact.
inline constexpr double kMaxRunSteps = 1e12;

/// A rough upper estimate of the memory a run of the scene needs (unit: bytes): the bodies (about
/// 1 KiB each with their neighbour rows), the neighbour grid over the dropped bed, the fields grid.
double estimatedSceneBytes(const Scene& scene, const Model& model);
/// The machine's physical memory (unit: bytes; 0 if unknown).
double physicalMemoryBytes();

/// A ParameterError of the engine about this scene, as the file's words: "FILE:LINE: plow.angle = 200:
/// must be in (0, 180)" (the key's line, the --set that gave it, or "the default value").
class ParameterError;
std::string sceneErrorText(const Scene& scene, const ParameterError& error);
/// How messages name an integrator ("velocity-Verlet", "symplectic-Euler", "Gear predictor-corrector").
const char* integratorLabel(Integrator integrator);

/// Builds the model and refuses a time step past the stability limit unless allowUnstable; refuses
/// a run of more than kMaxRunSteps steps and a scene that needs more memory than the machine has.
/// ParameterErrors become SceneFileErrors with the line of the offending key.
Model checkScene(const Scene& scene, bool allowUnstable);

/// The scene as TOML text (every parameter, defaults included): parseScene(sceneToToml(s)) == s.
std::string sceneToToml(const Scene& scene);
/// The same, as a JSON object (for summary.json).
std::string sceneToJson(const Scene& scene);


/// Levenshtein distance (for "did you mean").
int editDistance(const std::string& a, const std::string& b);

}  // namespace furrow
