// furrow — a plain driver for profilers (perf, callgrind): prepares a bed of N grains with the plow,
// runs until the mound forms, then times S steps.   profile_run [grains] [steps] [threads]
// or continues a saved bed without a plow:           profile_run STATE_FILE [steps] [threads]
// Words after the third argument: "float" runs the pair kernel in float ([numerics] precision);
// "adaptive" runs with [numerics] activity = "adaptive" (from a state file: after three sleep times, as
// BM_StepPaperPlowAdaptive; FURROW_ADAPTIVE_STATE=FILE keeps that state there and reuses it); a word
// ending in ".toml" runs the state with that scene file's parameters instead of the benchmarks' paper scene
// (a checkpoint of `furrow run`, e.g. the whole paper run's mid-run state: as it is, without the three
// sleep times, its sleep state taken from the file). FURROW_SLEEP_SPEED and the other thresholds as in
// bench/paper_scene.h (then give FURROW_ADAPTIVE_STATE a file of its own). FURROW_LOOP_TUNING=off runs every
// loop on all threads (World::setLoopTuning: the pool's tuner does not send loops to the stepping thread alone).
// Prints the process's CPU time and the calling (stepping) thread's, which a loaded machine does not inflate, the state
// hash and the trajectory hash (without the ledger's dissipated energies, whose rounding a regrouped booking changes).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

#include "bed_file.h"
#include "paper_scene.h"
#include "scene_file.h"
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
    bool adaptive = false;
    std::string sceneFile;
    for (int k = 4; k < argc; ++k) {
        const std::string word = argv[k];
        if (word == "float") scene.numerics.precision = furrow::Precision::singlePrecision;
        if (word == "adaptive") adaptive = true;
        if (word.size() > 5 && word.ends_with(".toml")) sceneFile = word;
    }
    if (!sceneFile.empty()) {
        scene = furrow::loadSceneFile(sceneFile).params;
        scene.numerics.threads = threads;
    }
    if (adaptive) scene.numerics.activity = furrow::ActivityMode::adaptive;
    furrow::bench::applyActivityOverrides(scene.numerics);  // FURROW_SLEEP_SPEED and the others
    furrow::World world(scene);
    if (const char* tuning = std::getenv("FURROW_LOOP_TUNING"); tuning && std::string(tuning) == "off") world.setLoopTuning(false);
    if (fromFile) {
        const char* kept = adaptive ? std::getenv("FURROW_ADAPTIVE_STATE") : nullptr;
        if (!sceneFile.empty()) {
            world.restoreState(furrow::loadState(argv[1]));
        } else if (kept && std::filesystem::exists(kept)) {
            world.restoreState(furrow::loadState(kept));
        } else {
            world.restoreState(furrow::loadState(argv[1]));
            if (adaptive) world.step(static_cast<long>(std::ceil(3 * scene.numerics.sleepTime / world.model().timeStep)));
            if (kept) furrow::saveState(world.captureState(), kept);
        }
        world.step(100);
    } else {
        world.prepareBed();
        world.placePlow();
        world.step(static_cast<long>(10.0 / world.model().timeStep));
    }
    auto cpuNow = [](clockid_t clock) {
        timespec t{};
        clock_gettime(clock, &t);
        return t.tv_sec + 1e-9 * t.tv_nsec;
    };
    const std::int64_t builds0 = world.captureState().listBuilds;
    const furrow::World::LoopCounts loops0 = world.loopCounts();
    const double cpu0 = cpuNow(CLOCK_PROCESS_CPUTIME_ID), thread0 = cpuNow(CLOCK_THREAD_CPUTIME_ID);
    const auto t0 = std::chrono::steady_clock::now();
    for (long done = 0; done < steps; done += 100) world.step(std::min(100L, steps - done));  // as furrow_bench

    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpuSeconds = cpuNow(CLOCK_PROCESS_CPUTIME_ID) - cpu0;
    const double threadSeconds = cpuNow(CLOCK_THREAD_CPUTIME_ID) - thread0;
    std::printf("cpu time: %.3g particle-steps per cpu-second\n", grains * steps / cpuSeconds);
    std::printf("cpu per 100 steps: process %.2f ms, stepping thread %.2f ms; awake fraction %.3f; state hash %016llx\n",
                1e5 * cpuSeconds / steps, 1e5 * threadSeconds / steps, world.observables().awakeFraction,
                static_cast<unsigned long long>(furrow::stateHash(world.state())));
    // The state hash includes the ledger's dissipated energies D_c, D_f, whose sums a regrouping of the
    // booking changes in the last bits; the trajectory's own bits are the hash without them.
    furrow::State trajectory = world.state();
    trajectory.ledger.collisionalDissipation = trajectory.ledger.frictionalDissipation = 0;
    const furrow::Observables& o = world.observables();
    std::printf("trajectory hash (the state hash with D_c = D_f = 0) %016llx; ledger D_c %.15g, D_f %.15g, residual %.6g; last step P_c %.17g, P_f %.17g\n",
                static_cast<unsigned long long>(furrow::stateHash(trajectory)), o.collisionalDissipation,
                o.frictionalDissipation, o.energyResidual, o.collisionalPower, o.frictionalPower);
    std::printf("%d grains, %d threads: %.3g particle-steps/s (%.1f us/step), %lld contacts, drag %.1f, %lld list builds\n",
                grains, threads, grains * steps / seconds, 1e6 * seconds / steps,
                static_cast<long long>(world.observables().contactCount), world.observables().dragForce,
                static_cast<long long>(world.captureState().listBuilds - builds0));
    // Which mode the timed steps ran in: the pool runs a loop on the stepping thread alone when its
    // tuner finds that faster (a loaded machine), so a 2-thread figure with many solo loops is not one
    // of two threads.
    const furrow::World::LoopCounts loops = world.loopCounts();
    std::printf("parallel loops: %lld on all threads, %lld on the stepping thread alone\n",
                static_cast<long long>(loops.parallel - loops0.parallel), static_cast<long long>(loops.solo - loops0.solo));
    return 0;
}
