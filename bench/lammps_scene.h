// furrow — the paper scene of bench_step.cpp, shared by the LAMMPS comparison tools
// (export_lammps.cpp, lammps_compare.cpp). Keep in step with paperScene() in bench_step.cpp.
#pragma once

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

}  // namespace furrow::bench
