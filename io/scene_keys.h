// furrow — the scene schema: one row per scene-file key (dotted name, unit, range, one-line doc,
// default). The same table parses scene files and --set overrides, writes scenes back, suggests the
// nearest key, words the range messages, documents the keys (docs/SCENE_KEYS.md, `furrow keys`) and
// gives the app its tooltips (findSceneKey).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "furrow/params.h"

namespace furrow {

/// What a key holds in the scene file.
enum class SceneKeyType {
    number,       ///< a float (an integer is accepted)
    integer,      ///< an integer
    boolean,      ///< true or false
    string,       ///< a string
    choice,       ///< one of the listed words
    numberOrWord, ///< a number, or the one word in choices ("auto", "steady")
    path,         ///< a file name, relative to the scene file's folder
    grainList,    ///< an array of tables ([[grains.list]])
};

/// Bounds of a number or integer key (finite numbers only): for the engine's parameters the very
/// ParamRange object declared beside the field in furrow/params.h.
using SceneKeyRange = ParamRange;

/// One key of the scene file.
struct SceneKey {
    std::string name;           ///< dotted, as in the file: "plow.angle", "grains.list[].x"
    SceneKeyType type = SceneKeyType::number;
    std::string unit;           ///< "d", "degrees", "sqrt(d/g)", ... ("" when dimensionless)
    SceneKeyRange range;        ///< for number, integer and numberOrWord keys
    std::string condition;      ///< when the range is checked ("plow.enabled", ...), "" always
    std::string doc;            ///< one line: what the key is
    std::string hint;           ///< appended to a range message: "90 is a vertical blade"
    std::vector<std::string> choices;  ///< the words of a choice (or the word of numberOrWord)
    std::string defaultText;    ///< the default as TOML ("45.0", "\"frozen_grains\"", "unset")
};

/// Every key, in the order of the reference (sections in file order).
const std::vector<SceneKey>& sceneKeys();
/// The key of a dotted name ("plow.angle", "grains.list[3].x" finds "grains.list[].x"), or null.
const SceneKey* findSceneKey(std::string_view dotted);
/// Sets a number or integer key of a scene by its dotted name, as `--set KEY=VALUE` would (type and
/// integer size checked; the range is checked when the scene is parsed or checked). For the app's
/// controls and for tests. Throws SceneFileError for an unknown or non-numeric key.
struct Scene;
void setSceneNumber(Scene& scene, std::string_view dotted, double value);

/// The scene key a ParameterError is about ("plow.angle", "grains.list[3].y"), or "" when the error
/// names no parameter or one the file cannot set.
struct ParamField;
std::string sceneKeyOf(const ParamField& field);
/// A ParameterError in the scene file's words: "plow.angle = 200: must be in (0, 180)" (its what()
/// spells the engine's C++ member instead). The value is read from params.
class ParameterError;
std::string sceneMessage(const ParameterError& error, const SceneParams& params);

/// The reference of every key as Markdown (docs/SCENE_KEYS.md is this text).
std::string sceneKeysMarkdown();

}  // namespace furrow
