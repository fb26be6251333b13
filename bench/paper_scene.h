// furrow — the benchmarks' paper scene (20 000 grains, L = 500 d, blade 40 d at 45°, v = 4, tip 3 d
// down), shared by bench_step.cpp and the LAMMPS comparison tools (export_lammps.cpp,
// lammps_compare.cpp). The cached states in bench-cache/ were made with it.
#pragma once

#include <cstdlib>

#include "furrow/params.h"

namespace furrow::bench {

inline SceneParams paperScene() {
    SceneParams scene;
    scene.name = "paper";
    scene.grains.count = 20000;
    scene.domain.length = 500;
    scene.plow.bladeLength = 40;
    scene.plow.angleOfAttack = 45;
    scene.plow.speed = 4;
    scene.plow.tipDepth = 3;
    scene.plow.loweringSpeed = 0.5;
    scene.numerics.threads = 1;
    return scene;
}

// Activity thresholds other than the defaults, for measuring them (furrow_activity_accuracy,
// furrow_profile_run): FURROW_SLEEP_SPEED, _SLEEP_TIME, _WAKE_SPEED, _WAKE_DISTANCE, _WAKE_ACCELERATION.
inline void applyActivityOverrides(NumericsParams& numerics) {
    auto setting = [](const char* name, double& value) {
        if (const char* text = std::getenv(name)) value = std::atof(text);
    };
    setting("FURROW_SLEEP_SPEED", numerics.sleepSpeed);
    setting("FURROW_SLEEP_TIME", numerics.sleepTime);
    setting("FURROW_WAKE_SPEED", numerics.wakeSpeed);
    setting("FURROW_WAKE_DISTANCE", numerics.wakeDistance);
    setting("FURROW_WAKE_ACCELERATION", numerics.wakeAcceleration);
}

}  // namespace furrow::bench
