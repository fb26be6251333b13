// furrow — `furrow info`: what a scene implies before running it.
#pragma once

#include <string>

#include "scene_file.h"

namespace furrow {

/// What a scene implies before running it (grain count, tau, damping, restitution ranges, dt margins,
/// run length and an estimated wall time, from timing 200 or more steps of the scene if calibrate, as a range with its roughness).
std::string describeScene(const Scene& scene, int threads, bool calibrate = true);

}  // namespace furrow
