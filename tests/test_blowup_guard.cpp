// furrow tests — the blow-up guard: an unstable time step stops the run with a clear message.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "test_support.h"

namespace furrow {
namespace {

/// A small settled bed (prepared at the default dt), to be restored into a scene with another dt.
State settledBed() {
    SceneParams scene;
    scene.grains.count = 80;
    scene.domain.length = 10.0;
    scene.plow.enabled = false;
    scene.preparation.settledKineticEnergy = 1e-3;
    World world(scene);
    world.prepareBed();
    return world.captureState();
}

SceneParams bedScene(double timeStepOverTau) {
    SceneParams scene;
    scene.grains.count = 80;
    scene.domain.length = 10.0;
    scene.plow.enabled = false;
    scene.numerics.timeStepOverTau = timeStepOverTau;
    return scene;
}

std::string formatted(double value) {
    std::ostringstream out;
    out << value;
    return out.str();
}

// dt/tau = 2 is far past the velocity-Verlet limit (~0.09 here): stepping a loaded bed throws
// BlowUpError within a few steps, and the message names the step, dt/tau and the stability limit.
TEST(BlowUpGuard, UnstableTimeStepThrowsWithClearMessage) {
    const State bed = settledBed();
    World world(bedScene(2.0));
    world.restoreState(bed);
    const double limit = world.model().stability.stableTimeStep / world.model().tau;
    ASSERT_LT(limit, 0.5);
    const std::int64_t firstStep = bed.step;
    std::int64_t calls = 0;
    std::string message;
    try {
        for (; calls < 1000; ++calls) world.step(1);
    } catch (const BlowUpError& error) {
        message = error.what();
        ++calls;
    }
    ASSERT_FALSE(message.empty()) << "no BlowUpError in 1000 steps at dt/tau = 2";
    EXPECT_LT(calls, 100);
    EXPECT_NE(message.find("step " + std::to_string(firstStep + calls)), std::string::npos) << message;
    EXPECT_NE(message.find("dt/tau"), std::string::npos) << message;
    EXPECT_NE(message.find("= 2"), std::string::npos) << message;  // the dt/tau in use
    EXPECT_NE(message.find(formatted(limit)), std::string::npos) << "limit " << limit << " not in: " << message;
}

// The same bed at the default dt/tau = 0.01 steps quietly, and the guard's measure stays small.
TEST(BlowUpGuard, StableTimeStepDoesNotThrow) {
    const State bed = settledBed();
    World world(bedScene(0.01));
    world.restoreState(bed);
    EXPECT_NO_THROW(world.step(2000));
    EXPECT_LT(world.observables().maxOverlapFraction, 0.05);
    EXPECT_TRUE(std::isfinite(world.observables().totalEnergy()));
}

// world.h: after BlowUpError "the state is then the failed one (do not continue from it),
// observables() still hold the last measured step's values": never a non-finite observable (with
// step(1), every step is measured).
// (Until 393df19 the header promised that the state itself was left at the last good step, which the
// engine never did; the contract was changed to this.)
TEST(BlowUpGuard, ObservablesKeepLastGoodStep) {
    const State bed = settledBed();
    World world(bedScene(2.0));
    world.restoreState(bed);
    Observables lastGood = world.observables();
    bool threw = false;
    for (int n = 0; n < 1000 && !threw; ++n) {
        try {
            world.step(1);
            lastGood = world.observables();
        } catch (const BlowUpError&) {
            threw = true;
        }
    }
    ASSERT_TRUE(threw);
    const Observables& o = world.observables();
    EXPECT_EQ(o.step, lastGood.step);
    EXPECT_EQ(o.totalEnergy(), lastGood.totalEnergy());
    EXPECT_TRUE(std::isfinite(o.totalEnergy()));
    EXPECT_LE(o.maxOverlapFraction, world.model().scene.numerics.maxOverlapFraction);
    EXPECT_EQ(world.state().step, o.step + 1) << "the state is the failed step's";
}

// With adaptive activity the kinetic energies are formed only on the steps a step(n) call publishes;
// on the others the guard reads the powers (every awake grain's v(n+1)). A blow-up then stops the run
// at the same step, with the same message, whether every step is published (step(1)) or only the
// call's last one (step(1000)).
TEST(BlowUpGuard, AdaptiveRunStopsAtTheSameStepWhateverTheCalls) {
    const State bed = settledBed();
    auto blowUp = [&](std::int64_t stepsPerCall) {
        SceneParams scene = bedScene(2.0);
        scene.numerics.activity = ActivityMode::adaptive;
        World world(scene);
        world.restoreState(bed);
        try {
            for (std::int64_t done = 0; done < 1000; done += stepsPerCall) world.step(stepsPerCall);
        } catch (const BlowUpError& error) {
            return std::pair<std::int64_t, std::string>{world.state().step, error.what()};
        }
        return std::pair<std::int64_t, std::string>{-1, ""};
    };
    const auto everyStep = blowUp(1), lastStepOnly = blowUp(1000);
    ASSERT_GE(everyStep.first, 0) << "no BlowUpError in 1000 steps at dt/tau = 2";
    EXPECT_EQ(lastStepOnly.first, everyStep.first);
    EXPECT_EQ(lastStepOnly.second, everyStep.second);
}

}  // namespace
}  // namespace furrow
