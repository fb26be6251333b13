// furrow — a plain driver for profilers (perf, callgrind): prepares a bed of N grains with the plow,
// runs until the mound forms, then times S steps.   profile_run [grains] [steps] [threads]
// or continues a saved bed without a plow:           profile_run STATE_FILE [steps] [threads]
// A fourth argument "float" runs the pair kernel in float ([numerics] precision).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

#include "bed_file.h"
#include "paper_scene.h"
#include "furrow/world.h"

int main(int argc, char** argv) {
    const bool fromFile = argc > 1 && std::atoi(argv[1]) == 0;
    int grains = argc > 1 && !fromFile ? std::atoi(argv[1]) : 4000;
    const long steps = argc > 2 ? std::atol(argv[2]) : 20000;
    const int threads = argc > 3 ? std::atoi(argv[3]) : 1;
    furrow::SceneParams scene;
    scene.grains.count = grains;
    scene.domain.length = grains / 40.0;  // bed about 40 d deep, as in the paper
    scene.plow.bladeLength = 20;
    scene.plow.loweringSpeed = 1.0;
    scene.numerics.threads = threads;
    scene.preparation.settledKineticEnergy = 1e-2;
    if (fromFile) {  // a cached benchmark state: the paper scene, with its plow if it has one
        const furrow::State bed = furrow::loadState(argv[1]);
        scene = furrow::bench::paperScene();
        scene.numerics.threads = threads;
        scene.plow.enabled = bed.plowDiskCount > 0;
        grains = bed.grainCount;
    }
    if (argc > 4 && std::string(argv[4]) == "float") scene.numerics.precision = furrow::Precision::singlePrecision;
    furrow::World world(scene);
    if (fromFile) {
        world.restoreState(furrow::loadState(argv[1]));
        world.step(100);
    } else {
        world.prepareBed();
        world.placePlow();
        world.step(static_cast<long>(10.0 / world.model().timeStep));
    }
    auto cpuNow = [] {
        timespec t{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
        return t.tv_sec + 1e-9 * t.tv_nsec;
    };
    const double cpu0 = cpuNow();
    const auto t0 = std::chrono::steady_clock::now();
    world.step(steps);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpuSeconds = cpuNow() - cpu0;
    std::printf("cpu time: %.3g particle-steps per cpu-second\n", grains * steps / cpuSeconds);
    std::printf("%d grains, %d threads: %.3g particle-steps/s (%.1f us/step), %lld contacts, drag %.1f\n", grains,
                threads, grains * steps / seconds, 1e6 * seconds / steps,
                static_cast<long long>(world.observables().contactCount), world.observables().dragForce);
    return 0;
}
