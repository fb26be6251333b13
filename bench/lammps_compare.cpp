// furrow — the furrow half of bench/compare_lammps.sh: continues a saved paper-scene state (with the
// plow, as in BM_StepPaperPlow) on one thread and times S steps after W warm-up steps.
//
//   lammps_compare STATE_FILE [steps = 2000] [warmup = 200] [threads = 1] [double | float]
//
// The fifth argument is furrow's [numerics] precision (compare_lammps.sh: PRECISION=float); LAMMPS
// gran/hooke is double, so "float" compares furrow's float kernel with it, not like with like.
// Prints one line starting "furrow:" with the particle-steps per second of wall-clock and of process
// CPU time (dynamic grains only, as LAMMPS is counted by compare_lammps.sh).
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <string>

#include "bed_file.h"
#include "furrow/world.h"
#include "paper_scene.h"

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: lammps_compare STATE_FILE [steps] [warmup] [threads] [double|float]\n");
        return 2;
    }
    try {
        const long steps = argc > 2 ? std::atol(argv[2]) : 2000;
        const long warmup = argc > 3 ? std::atol(argv[3]) : 200;
        furrow::SceneParams scene = furrow::bench::paperScene();
        scene.numerics.threads = argc > 4 ? std::atoi(argv[4]) : 1;
        const std::string precision = argc > 5 ? argv[5] : "double";
        if (precision != "double" && precision != "float") {
            std::fprintf(stderr, "lammps_compare: precision '%s' is neither double nor float\n", precision.c_str());
            return 2;
        }
        if (precision == "float") scene.numerics.precision = furrow::Precision::singlePrecision;
        const furrow::State saved = furrow::loadState(argv[1]);
        scene.plow.enabled = saved.plowDiskCount > 0;
        furrow::World world(scene);
        world.restoreState(saved);
        world.step(warmup);
        auto cpuNow = [] {
            timespec t{};
            clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
            return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
        };
        const std::int64_t builds0 = world.captureState().listBuilds;
        const double cpu0 = cpuNow();
        const auto t0 = std::chrono::steady_clock::now();
        world.step(steps);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpuSeconds = cpuNow() - cpu0;
        const std::int64_t builds = world.captureState().listBuilds - builds0;
        const auto& o = world.observables();
        const double grains = world.state().grainCount;
        std::printf("furrow: %s, %s kernel, %.0f grains, %ld steps, %d threads, %.4f s wall, %.4f s cpu, %.6g particle-steps/s, "
                    "%.6g per cpu-second, %lld list builds, %lld contacts, drag %.2f lift %.2f\n",
                    precision.c_str(), furrow::simdPathName(world.simdPath()), grains, steps, scene.numerics.threads, seconds, cpuSeconds,
                    grains * static_cast<double>(steps) / seconds, grains * static_cast<double>(steps) / cpuSeconds,
                    static_cast<long long>(builds), static_cast<long long>(o.contactCount), o.dragForce, o.liftForce);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "lammps_compare: %s\n", error.what());
        return 1;
    }
    return 0;
}
