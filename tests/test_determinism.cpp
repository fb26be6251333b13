// furrow tests — determinism: a seed fixes the run, and the thread count does not change it.
#include <gtest/gtest.h>

#include <thread>

#include <chrono>

#include <algorithm>
#include <atomic>
#include <utility>

#include "test_support.h"

namespace furrow {
namespace {

SceneParams tinyBed(std::uint64_t seed) {
    SceneParams scene;
    scene.grains.count = 120;
    scene.domain.length = 12.0;
    scene.plow.enabled = false;
    scene.preparation.seed = seed;
    scene.preparation.settledKineticEnergy = 1e-3;
    return scene;
}

std::uint64_t hashAfterPreparation(std::uint64_t seed, std::int64_t steps) {
    World world(tinyBed(seed));
    world.prepareBed();
    world.step(steps);
    return stateHash(world.state());
}

// Same seed, same bed, bit for bit; a different seed gives a different bed (so the check can fail).
TEST(Determinism, SameSeedSameHash) {
    const std::uint64_t a = hashAfterPreparation(7, 500);
    const std::uint64_t b = hashAfterPreparation(7, 500);
    const std::uint64_t c = hashAfterPreparation(8, 500);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, c);
}

// The hash covers the dynamic state: one more step changes it.
TEST(Determinism, HashSeesOneStep) {
    World world(tinyBed(7));
    world.prepareBed();
    const std::uint64_t before = stateHash(world.state());
    world.step(1);
    EXPECT_NE(stateHash(world.state()), before);
}

/// A plowing run over a bed of more than two parallel chunks (kChunkSize = 256 grains), so two
/// threads really split the work. The bed is prepared once (single-threaded) and restored.
SceneParams plowRunScene() {
    SceneParams scene = testing::smallPlowScene(600, 30.0, 6.0, 1.5);
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    scene.preparation.seed = 3;
    return scene;
}

std::uint64_t plowRunHash(const State& bed, int threadsDuringRun, bool switchMidway) {
    World world(plowRunScene());
    world.restoreState(bed);
    world.placePlow();
    world.setThreads(threadsDuringRun);
    world.setLoopTuning(false);  // every loop on all threads (the tuner may keep a loaded machine's on one)
    world.step(1000);
    if (switchMidway) world.setThreads(threadsDuringRun == 1 ? 2 : 1);
    world.step(1000);
    EXPECT_GT(world.observables().injectedWork, 0.0) << "the plow never touched the bed";
    return stateHash(world.state());
}

// threads = 1 and threads = 2 give the same hash on a plowing run, also when switched midway.
TEST(Determinism, ThreadCountDoesNotChangeHash) {
    World preparer(plowRunScene());
    preparer.prepareBed();
    const State bed = preparer.captureState();
    const std::uint64_t one = plowRunHash(bed, 1, false);
    const std::uint64_t two = plowRunHash(bed, 2, false);
    const std::uint64_t switched = plowRunHash(bed, 2, true);
    EXPECT_EQ(one, two);
    EXPECT_EQ(one, switched);
}

// Core sharing (the app drawing its window): a flag toggled from another thread while two threads
// step sends stages to the stepping thread alone now and then; the run is unchanged.
TEST(Determinism, CoreSharingFlagDoesNotChangeHash) {
    World preparer(plowRunScene());
    preparer.prepareBed();
    const State bed = preparer.captureState();
    const std::uint64_t plain = plowRunHash(bed, 2, false);
    World world(plowRunScene());
    world.restoreState(bed);
    world.placePlow();
    world.setThreads(2);
    std::atomic<bool> drawing{false}, done{false};
    world.setCoreSharingFlag(&drawing);
    std::thread ui([&] {
        while (!done.load()) {
            drawing.store(!drawing.load());
            std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
    });
    world.step(2000);
    done.store(true);
    ui.join();
    world.setCoreSharingFlag(nullptr);
    EXPECT_EQ(stateHash(world.state()), plain);
}

/// The plowing run stepped in calls of `call` steps (the last call shorter), with activity `mode`.
std::pair<std::uint64_t, Observables> steppedInCalls(const State& bed, ActivityMode mode, std::int64_t call) {
    SceneParams scene = plowRunScene();
    scene.numerics.activity = mode;
    scene.numerics.sleepTime = 0.1;  // (450 steps) so grains sleep and wake within the run
    World world(scene);
    world.restoreState(bed);
    world.placePlow();
    const std::int64_t steps = 2000;
    for (std::int64_t done = 0; done < steps; done += call) world.step(std::min(call, steps - done));
    return {stateHash(world.state()), world.observables()};
}

// The observables only outputs read are measured at the last step of each step() call: how a run is cut
// into calls changes neither the state nor what is measured at its end (every activity mode).
TEST(Determinism, StepCallsDoNotChangeResults) {
    World preparer(plowRunScene());
    preparer.prepareBed();
    const State bed = preparer.captureState();
    for (const ActivityMode mode : {ActivityMode::all, ActivityMode::adaptive}) {
        const auto [wholeHash, whole] = steppedInCalls(bed, mode, 2000);
        ASSERT_GT(whole.liftForce, 0.0) << "the plow never touched the bed";
        ASSERT_GT(whole.contactLength, 0.0);
        if (mode == ActivityMode::adaptive) {
            ASSERT_LT(whole.awakeFraction, 0.99) << "nothing fell asleep";
        }
        for (const std::int64_t call : {1, 37, 50}) {
            const auto [hash, o] = steppedInCalls(bed, mode, call);
            EXPECT_EQ(hash, wholeHash) << "calls of " << call;
            EXPECT_EQ(o.step, whole.step);
            EXPECT_EQ(o.liftForce, whole.liftForce) << "calls of " << call;
            EXPECT_EQ(o.dragForce, whole.dragForce);
            EXPECT_EQ(o.contactLength, whole.contactLength);
            EXPECT_EQ(o.plowedMassArea, whole.plowedMassArea);
            EXPECT_EQ(o.plowedMassMomentum, whole.plowedMassMomentum);
            EXPECT_EQ(o.plowedMassGeometric, whole.plowedMassGeometric);
            EXPECT_EQ(o.totalEnergy(), whole.totalEnergy());
            EXPECT_EQ(o.energyResidual, whole.energyResidual);
            EXPECT_EQ(o.awakeFraction, whole.awakeFraction);
        }
    }
}

// numerics.threads in the scene: a restored bed steps to the same hash with 1 and 2 threads.
TEST(Determinism, SceneThreadsGiveSameHash) {
    SceneParams scene = tinyBed(5);
    scene.grains.count = 600;
    scene.domain.length = 30.0;
    World preparer(scene);
    preparer.prepareBed();
    const State bed = preparer.captureState();
    World single(scene);
    scene.numerics.threads = 2;
    World dual(scene);
    EXPECT_EQ(dual.model().scene.numerics.threads, 2);
    single.restoreState(bed);
    dual.restoreState(bed);
    single.step(1000);
    dual.step(1000);
    EXPECT_EQ(stateHash(single.state()), stateHash(dual.state()));
}

}  // namespace
}  // namespace furrow
