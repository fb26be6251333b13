// furrow tests — adaptive activity (numerics.activity = "adaptive"): grains that stay still fall
// asleep, a disturbance wakes them, and the run stays deterministic, resumable and energy-conserving.
// Every test is driven by simulated steps; the hold time is shortened so the small beds sleep fast.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "bed_file.h"
#include "scene_keys.h"
#include "test_support.h"

namespace furrow {
namespace {

constexpr double kHoldTime = 0.25;  // sqrt(d/g): ~1100 steps at dt = tau / 100

SceneParams adaptive(SceneParams scene) {
    scene.numerics.activity = ActivityMode::adaptive;
    scene.numerics.sleepTime = kHoldTime;
    return scene;
}

/// A 600-grain bed (three chunks of 256, so two threads split the work), prepared with every grain
/// awake, once for the whole file.
SceneParams bedScene() {
    SceneParams scene = testing::smallPlowScene(600, 30.0, 6.0, 1.5);
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    scene.preparation.seed = 3;
    return scene;
}

State prepareBed(FloorKind floor) {
    SceneParams scene = bedScene();
    scene.domain.floor = floor;
    scene.plow.enabled = false;
    scene.preparation.settledKineticEnergy = 1e-5;  // still: no grain left rolling on the surface
    World world(scene);
    world.prepareBed();
    return world.captureState();
}

const State& preparedBed() {
    static const State bed = prepareBed(bedScene().domain.floor);
    return bed;
}

int sleepingCount(const State& s) {
    return static_cast<int>(std::count(s.quietSteps.begin(), s.quietSteps.end(), kAsleep));
}

/// The prepared bed (of bedScene's floor unless another bed is given) run with activity until every
/// grain sleeps (or maxSteps).
State asleepBed(std::int64_t maxSteps = 20000, const State* prepared = nullptr, FloorKind floor = bedScene().domain.floor) {
    SceneParams scene = adaptive(bedScene());
    scene.domain.floor = floor;
    scene.plow.enabled = false;
    World world(scene);
    world.restoreState(prepared ? *prepared : preparedBed());
    for (std::int64_t done = 0; done < maxSteps && sleepingCount(world.state()) < world.state().grainCount; done += 500)
        world.step(500);
    return world.captureState();
}

// A settled bed falls asleep within a few hold times, and once asleep it no longer creeps: positions
// stay exactly where they are (regularized Coulomb lets the same bed creep with activity = "all").
TEST(Activity, SettledBedFallsAsleepAndStopsCreeping) {
    SceneParams scene = adaptive(bedScene());
    scene.plow.enabled = false;
    World world(scene);
    world.restoreState(preparedBed());
    EXPECT_EQ(sleepingCount(world.state()), 0);
    EXPECT_EQ(world.observables().awakeFraction, 1.0);
    std::int64_t steps = 0;
    while (sleepingCount(world.state()) < world.state().grainCount && steps < 20000) {
        world.step(100);
        steps += 100;
    }
    const int hold = static_cast<int>(std::ceil(kHoldTime / world.model().timeStep));
    EXPECT_EQ(sleepingCount(world.state()), world.state().grainCount) << "after " << steps << " steps";
    EXPECT_GE(steps, hold) << "nothing may sleep before the hold time";
    EXPECT_LT(steps, 8 * hold);
    world.step(10);
    EXPECT_EQ(world.observables().awakeFraction, 0.0);
    const State before = world.captureState();
    world.step(2000);
    const State& after = world.state();
    for (int i = 0; i < after.grainCount; ++i) {
        ASSERT_EQ(after.x[i], before.x[i]) << "grain " << i;
        ASSERT_EQ(after.y[i], before.y[i]) << "grain " << i;
    }
    // The same bed with every grain integrated keeps moving (creep), so the check above can fail.
    SceneParams all = bedScene();
    all.plow.enabled = false;
    World reference(all);
    reference.restoreState(preparedBed());
    reference.step(steps);
    const State creepFrom = reference.captureState();
    reference.step(2000);
    double largest = 0;
    for (int i = 0; i < creepFrom.grainCount; ++i)
        largest = std::max(largest, std::hypot(reference.state().x[i] - creepFrom.x[i], reference.state().y[i] - creepFrom.y[i]));
    EXPECT_GT(largest, 0.0);
}

// A grain dropped onto the sleeping bed wakes the grains it lands on; the disturbance dies out and
// the bed falls asleep again. The energy ledger stays closed through it.
TEST(Activity, DroppedGrainWakesWhatItHits) {
    State s = asleepBed();
    ASSERT_EQ(sleepingCount(s), s.grainCount);
    // The highest grain, lifted 4 d and thrown down at 2 sqrt(g d), awake.
    int top = 0;
    for (int i = 1; i < s.grainCount; ++i)
        if (s.y[i] > s.y[top]) top = i;
    s.y[top] += 4.0;
    s.vy[top] = -2.0;
    s.quietSteps[top] = 0;
    s.listReferenceX.clear();  // it moved: a fresh neighbour list
    s.listReferenceY.clear();
    SceneParams scene = adaptive(bedScene());
    scene.plow.enabled = false;
    World world(scene);
    world.restoreState(s);
    world.resetLedger();
    world.step(1);
    EXPECT_EQ(sleepingCount(world.state()), s.grainCount - 1);
    int mostAwake = 0;
    for (int k = 0; k < 60; ++k) {  // it lands after about 1.5 time units (6700 steps)
        world.step(200);
        mostAwake = std::max(mostAwake, world.state().grainCount - sleepingCount(world.state()));
    }
    EXPECT_GT(mostAwake, 3) << "the impact woke no grain";
    EXPECT_LT(mostAwake, world.state().grainCount) << "a single grain woke the whole bed";
    for (int k = 0; k < 100 && sleepingCount(world.state()) < world.state().grainCount; ++k) world.step(500);
    EXPECT_EQ(sleepingCount(world.state()), world.state().grainCount) << "the bed did not fall asleep again";
    const Observables& o = world.observables();
    EXPECT_GT(o.sleepDissipation, 0.0);
    // The drop brings in m g h + ½ m v² ~ 6 m̄ g d; the residual is a small part of what was dissipated.
    const double dissipated = o.collisionalDissipation + o.frictionalDissipation + o.sleepDissipation;
    EXPECT_GT(dissipated, 1.0);
    EXPECT_LT(std::fabs(o.energyResidual), 0.01 * dissipated) << "residual " << o.energyResidual;
}

// The wake rule holds at every step, also at a list build that sorts the grains: no grain moving well
// above wake_speed ends a step touching a grain that still sleeps. A rain of grains onto the sleeping
// bed with a thin skin rebuilds (and, with sort_interval = 1, sorts) the list at nearly every step; the
// wake stage must then read the awake grains in their new order.
TEST(Activity, WakeRuleHoldsAtSortingListBuilds) {
    State s = asleepBed();
    ASSERT_EQ(sleepingCount(s), s.grainCount);
    std::vector<int> order(static_cast<size_t>(s.grainCount));
    for (int i = 0; i < s.grainCount; ++i) order[static_cast<size_t>(i)] = i;
    std::sort(order.begin(), order.end(), [&](int a, int b) { return s.y[a] > s.y[b]; });
    for (int k = 0; k < 12; ++k) {  // the twelve highest grains, lifted 1 d and thrown along the surface
        const int i = order[static_cast<size_t>(k)];
        s.y[i] += 1.0;
        s.vx[i] = 3.0;
        s.vy[i] = -1.0;
        s.quietSteps[i] = 0;
    }
    s.listReferenceX.clear();
    s.listReferenceY.clear();
    SceneParams scene = adaptive(bedScene());
    scene.plow.enabled = false;
    scene.numerics.skin = 0.002;     // a fast grain uses it up in about a step
    scene.numerics.sortInterval = 1;
    World world(scene);
    world.restoreState(s);
    const double fast = 2 * scene.numerics.wakeSpeed;
    const double length = scene.domain.length;
    int checked = 0;
    for (int step = 0; step < 3000; ++step) {
        world.step(1);
        const State& now = world.state();
        for (int i = 0; i < now.grainCount; ++i) {
            if (now.quietSteps[i] == kAsleep || std::hypot(now.vx[i], now.vy[i]) < fast) continue;
            for (int j = 0; j < now.grainCount; ++j) {
                if (now.quietSteps[j] != kAsleep) continue;
                double dx = now.x[i] - now.x[j];
                dx -= length * std::nearbyint(dx / length);
                const double dy = now.y[i] - now.y[j], touch = now.radius[i] + now.radius[j];
                ++checked;
                ASSERT_GE(dx * dx + dy * dy, touch * touch)
                    << "step " << now.step << ": grain " << now.grainId[i] << " at speed "
                    << std::hypot(now.vx[i], now.vy[i]) << " touches sleeping grain " << now.grainId[j];
            }
        }
    }
    EXPECT_GT(checked, 0);
    EXPECT_LT(sleepingCount(world.state()), world.state().grainCount) << "the rain woke no grain";
}

// The blade, lowered onto a sleeping bed, wakes what comes within the wake distance of it, and leaves
// the far side of the bed asleep.
TEST(Activity, BladeWakesWhatItApproaches) {
    const State bed = asleepBed();
    ASSERT_EQ(sleepingCount(bed), bed.grainCount);
    SceneParams scene = adaptive(bedScene());
    World world(scene);
    world.restoreState(bed);
    world.placePlow();
    world.step(50);
    const State& s = world.state();
    const double wake = scene.numerics.wakeDistance;
    ASSERT_GT(s.plowDiskCount, 0);
    // Distance of a grain's surface to the nearest blade disk's surface.
    auto gap = [&](int i) {
        double best = 1e300;
        for (int b = s.firstPlowDisk(); b < s.bodyCount(); ++b) {
            double dx = s.x[i] - s.x[b];
            dx -= scene.domain.length * std::nearbyint(dx / scene.domain.length);
            best = std::min(best, std::hypot(dx, s.y[i] - s.y[b]) - s.radius[i] - s.radius[b]);
        }
        return best;
    };
    int near = 0, farAwake = 0, far = 0;
    for (int i = 0; i < s.grainCount; ++i) {
        const double g = gap(i);
        if (g < wake - 0.05) {
            ++near;
            EXPECT_NE(s.quietSteps[i], kAsleep) << "grain " << i << " is " << g << " d from the blade and sleeps";
        } else if (g > wake + 6.0) {
            ++far;
            if (s.quietSteps[i] != kAsleep) ++farAwake;
        }
    }
    EXPECT_GT(near, 0);
    EXPECT_GT(far, 100);
    EXPECT_EQ(farAwake, 0) << "grains far from the blade woke before any disturbance reached them";
}

/// A plowing run with activity: the bed sleeps first, then the blade comes down and plows. In this
/// small bed the blade's impact soon sets every grain moving (as with activity = "all": more than 500
/// of the 600 grains faster than wake_speed); sleeping counts the grains asleep while the blade works.
struct PlowRun {
    std::uint64_t hash;
    Observables observables;
    int sleeping;
    World::LoopCounts loops;
};

/// everyLoopParallel: the pool's tuner off (World::setLoopTuning), every loop on all threads.
PlowRun plowRun(int threads, std::int64_t steps, bool switchMidway, bool everyLoopParallel = false) {
    static const State bed = asleepBed();
    SceneParams scene = adaptive(bedScene());
    World world(scene);
    world.restoreState(bed);
    world.placePlow();
    world.setThreads(threads);
    world.setLoopTuning(!everyLoopParallel);
    int sleepingWhileWorking = 0;
    for (std::int64_t done = 0; done < steps; done += 250) {
        if (switchMidway && done == steps / 2) world.setThreads(threads == 1 ? 2 : 1);
        world.step(std::min<std::int64_t>(250, steps - done));
        if (world.observables().injectedWork > 0)
            sleepingWhileWorking = std::max(sleepingWhileWorking, sleepingCount(world.state()));
    }
    return {stateHash(world.state()), world.observables(), sleepingWhileWorking, world.loopCounts()};
}

// Sleeping grains change nothing about determinism: 1 and 2 threads, and a switch midway, give one hash.
TEST(Activity, ThreadCountDoesNotChangeHash) {
    const PlowRun one = plowRun(1, 6000, false);
    const PlowRun two = plowRun(2, 6000, false);
    const PlowRun switched = plowRun(2, 6000, true);
    EXPECT_EQ(one.hash, two.hash);
    EXPECT_EQ(one.hash, switched.hash);
    EXPECT_GT(one.observables.injectedWork, 0.0) << "the plow never touched the bed";
    EXPECT_GT(one.sleeping, 100) << "nothing slept while plowing: the test would not test sleeping";
}

// Every loop on all threads (the tuner may leave a loaded machine's runs on the stepping thread): the
// contact stage's one loop, whose gathers wait for the kernels of other threads' shares, gives one
// thread's hash on 2, 3 and 4 threads, with shares of the three chunks empty and more threads than cores
// (a thread waited for may be preempted).
TEST(Activity, EveryLoopOnAllThreadsGivesOneThreadsHash) {
    const PlowRun one = plowRun(1, 3000, false);
    for (const int threads : {2, 3, 4}) {
        const PlowRun many = plowRun(threads, 3000, false, true);
        EXPECT_EQ(many.hash, one.hash) << threads << " threads";
        EXPECT_EQ(many.loops.solo, 0) << threads << " threads";
        EXPECT_GT(many.loops.parallel, 3000) << threads << " threads";
    }
    EXPECT_GT(one.sleeping, 100) << "nothing slept while plowing: the test would not test sleeping";
}

// A state saved mid-run (through the state file's bytes, sleep state and all) continues bit-identically.
TEST(Activity, ResumeThroughStateFileIsBitIdentical) {
    static const State bed = asleepBed();
    SceneParams scene = adaptive(bedScene());
    World straight(scene);
    straight.restoreState(bed);
    straight.placePlow();
    straight.step(1000);  // the blade is in the bed, most of it still asleep
    const std::vector<char> bytes = stateFileBytes(straight.captureState());
    straight.step(3000);
    const State saved = parseStateFile(bytes, "checkpoint");
    EXPECT_GT(sleepingCount(saved), 0);
    EXPECT_LT(sleepingCount(saved), saved.grainCount);
    World resumed(scene);
    resumed.restoreState(saved);
    resumed.setThreads(2);
    resumed.setLoopTuning(false);  // every loop on both threads
    resumed.step(3000);
    EXPECT_EQ(stateHash(resumed.state()), stateHash(straight.state()));
    EXPECT_EQ(resumed.observables().liftForce, straight.observables().liftForce);
    EXPECT_EQ(resumed.observables().elastic, straight.observables().elastic);
    EXPECT_EQ(resumed.observables().energyResidual, straight.observables().energyResidual);
    EXPECT_EQ(resumed.observables().plowedMassArea, straight.observables().plowedMassArea);
}

// The ledger closes with sleeping grains while plowing: W_i = (E - E0) + D_c + D_f + D_sleep within
// 0.5 % of W_i (as tests/test_energy_ledger.cpp for activity = "all").
TEST(Activity, LedgerClosesWithSleepingGrains) {
    const PlowRun run = plowRun(1, 8000, false);
    const Observables& o = run.observables;
    EXPECT_GT(run.sleeping, 100);
    EXPECT_GT(o.injectedWork, 400.0);
    EXPECT_LT(std::fabs(o.energyResidual), 0.005 * o.injectedWork)
        << "residual " << o.energyResidual << " of injected work " << o.injectedWork << " (sleep " << o.sleepDissipation << ")";
}

// Adaptive activity books P_c and P_f per body in the force gather: the awake grains' side with their
// v(n+1) (a sleeping grain is at rest), then the blade's and the floor's side. A recording forms each
// contact's own powers by the pair formula (MODEL.md, "Energy"): they must add up to the step's powers
// (the same sums regrouped: to rounding), and recording must not change what a step reports. On a bed
// partly asleep with the blade in it, on floor grains and on a flat wall (booked with its grains).
class ActivityPowers : public ::testing::TestWithParam<FloorKind> {};

TEST_P(ActivityPowers, RecordedContactsAddUpToTheStepsPowers) {
    const FloorKind floor = GetParam();
    const State bed = floor == bedScene().domain.floor ? asleepBed() : [&] {
        const State prepared = prepareBed(floor);
        return asleepBed(20000, &prepared, floor);
    }();
    ASSERT_EQ(sleepingCount(bed), bed.grainCount);
    SceneParams scene = adaptive(bedScene());
    scene.domain.floor = floor;
    World preparer(scene);
    preparer.restoreState(bed);
    preparer.placePlow();
    preparer.step(1000);  // the blade is in the bed (on the flat wall it has woken most of it)
    const State start = preparer.captureState();
    World plain(scene), sampled(scene);
    plain.restoreState(start);
    sampled.restoreState(start);
    int recordedSteps = 0, differingSteps = 0, leastAsleep = bed.grainCount, mostAsleep = 0;
    double largestBladePower = 0, largestWallPower = 0;
    for (int step = 0; step < 300; ++step) {
        const bool record = step % 7 == 3;
        sampled.setContactRecording(record);
        plain.step();
        sampled.step();
        recordedSteps += record;
        const Observables& a = plain.observables();
        const Observables& b = sampled.observables();
        if (a.collisionalPower != b.collisionalPower || a.frictionalPower != b.frictionalPower) ++differingSteps;
        leastAsleep = std::min(leastAsleep, sleepingCount(plain.state()));
        mostAsleep = std::max(mostAsleep, sleepingCount(plain.state()));
        if (!record) continue;
        double collisional = 0, frictional = 0, scale = 0;
        const State& s = sampled.state();
        sampled.forEachContact([&](const ContactRecord& c) {
            collisional += c.collisionalPower;
            frictional += c.frictionalPower;
            scale += std::fabs(c.collisionalPower) + std::fabs(c.frictionalPower);
            const double power = std::fabs(c.collisionalPower) + std::fabs(c.frictionalPower);
            if (c.bodyB >= s.firstPlowDisk()) largestBladePower = std::max(largestBladePower, power);
            if (c.bodyB < 0) largestWallPower = std::max(largestWallPower, power);
            if (s.quietSteps[c.bodyA] == kAsleep && (c.bodyB < 0 || (c.bodyB < s.grainCount && s.quietSteps[c.bodyB] == kAsleep))) {
                EXPECT_EQ(power, 0.0) << "a contact of sleeping grains dissipates";
            }
        });
        EXPECT_NEAR(collisional, b.collisionalPower, 1e-12 * scale) << "step " << step;
        EXPECT_NEAR(frictional, b.frictionalPower, 1e-12 * scale) << "step " << step;
    }
    EXPECT_EQ(differingSteps, 0) << "of " << recordedSteps << " recorded steps";
    EXPECT_EQ(stateHash(plain.state()), stateHash(sampled.state()));
    // What the test needs to test: sleeping and awake grains, the blade dissipating, and the wall.
    EXPECT_GT(leastAsleep, floor == FloorKind::flatWall ? 10 : 100) << "most asleep " << mostAsleep;
    EXPECT_LT(mostAsleep, bed.grainCount) << "least asleep " << leastAsleep;
    EXPECT_GT(largestBladePower, 0.0) << "no blade contact dissipated";
    if (floor == FloorKind::flatWall) {
        EXPECT_GT(largestWallPower, 0.0) << "no wall contact dissipated";
    }
}

INSTANTIATE_TEST_SUITE_P(Floors, ActivityPowers, ::testing::Values(FloorKind::frozenGrains, FloorKind::flatWall),
                         [](const auto& param) { return param.param == FloorKind::flatWall ? "FlatWall" : "FloorGrains"; });

// A state with sleeping grains restored with activity = "all" wakes every grain (they are at rest).
TEST(Activity, AllWakesASleepingState) {
    const State bed = asleepBed();
    SceneParams scene = bedScene();
    scene.plow.enabled = false;
    World world(scene);
    world.restoreState(bed);
    EXPECT_TRUE(world.state().quietSteps.empty());
    EXPECT_EQ(world.observables().awakeFraction, 1.0);
    world.step(10);
}

// Bad thresholds and the spring model are refused, naming the key.
TEST(Activity, BadSettingsAreRefused) {
    SceneParams scene = adaptive(bedScene());
    scene.numerics.wakeSpeed = 0.5 * scene.numerics.sleepSpeed;
    EXPECT_THROW(
        {
            try {
                World world(scene);
            } catch (const ParameterError& e) {
                EXPECT_EQ(sceneKeyOf(e.field()), "numerics.sleep_speed") << e.what();
                EXPECT_NE(std::string(e.what()).find("wake speed"), std::string::npos) << e.what();
                throw;
            }
        },
        ParameterError);
    scene = adaptive(bedScene());
    scene.material.tangentialModel = TangentialModel::spring;
    EXPECT_THROW(World{scene}, ParameterError);
    // A state claiming a sleeping grain that moves is refused.
    State bad = preparedBed();
    bad.quietSteps.assign(static_cast<size_t>(bad.grainCount), 0);
    bad.quietSteps[5] = kAsleep;
    bad.vx[5] = 0.1;
    EXPECT_THROW(checkStateArrays(bad), StateError);
}

}  // namespace
}  // namespace furrow
