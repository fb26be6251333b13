// furrow — the scene's bed: a prepared bed loaded and checked against the scene, or prepared and saved
// (`furrow prepare`).
#pragma once

#include <csignal>
#include <string>

#include "furrow/state.h"
#include "scene_file.h"

namespace furrow {

/// The scene's [bed] file, checked against the scene (grain count, floor, width; no plow). Throws
/// CommandError naming the file and the fix.
State loadBed(const Scene& scene);

/// Prepares the scene's bed and saves it with saveState; refuses an existing file unless force.
void prepareBedFile(const Scene& scene, const std::string& path, bool force, bool quiet, bool allowUnstable,
                    int threads, const volatile std::sig_atomic_t* stopRequested);

}  // namespace furrow
