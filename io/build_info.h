// furrow — what the binary was built from (generated at configure time; see build_info.cpp.in).
#pragma once

namespace furrow {

/// The text of assets/scenes/default.toml, embedded at build time (runs from any folder).
const char* defaultSceneText();
/// The text of assets/scenes/pyramid.toml (the creep demo), embedded the same way.
const char* pyramidSceneText();
/// The project version, e.g. "0.1.0".
const char* furrowVersion();
/// The git commit the build was configured from ("unknown" outside a checkout; set at configure time).
const char* furrowCommit();

}  // namespace furrow
