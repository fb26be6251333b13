// furrow — the benchmarks' paper scene (20 000 grains, L = 500 d, blade 40 d at 45°, v = 4, tip 3 d
// down), shared by bench_step.cpp and the LAMMPS comparison tools (export_lammps.cpp,
// lammps_compare.cpp). The cached states in bench-cache/ were made with it.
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
