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
    const double limit = world.model().stableTimeStep / world.model().tau;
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

// world.h: "Throws BlowUpError (with the state left at the last good step's values)". After the
// throw the state must be the one before the failing step: same hash, same step count, finite.
// ENGINE BUG (see the report): World::Impl::stepOnce (world.cpp) mutates the state in kickDrift /
// gatherKick and only then runs the guard in measure(), with no rollback, so the state left behind is
// the bad one (step already incremented, overlaps past the guard or non-finite values).
TEST(BlowUpGuard, EngineBug_StateLeftAtLastGoodStep) {
    const State bed = settledBed();
    World world(bedScene(2.0));
    world.restoreState(bed);
    std::uint64_t lastGoodHash = stateHash(world.state());
    std::int64_t lastGoodStep = world.state().step;
    bool threw = false;
    for (int n = 0; n < 1000 && !threw; ++n) {
        try {
            world.step(1);
            lastGoodHash = stateHash(world.state());
            lastGoodStep = world.state().step;
        } catch (const BlowUpError&) {
            threw = true;
        }
    }
    ASSERT_TRUE(threw);
    const State& s = world.state();
    EXPECT_EQ(s.step, lastGoodStep);
    EXPECT_EQ(stateHash(s), lastGoodHash);
    bool finite = true;
    for (int i = 0; i < s.grainCount; ++i)
        finite = finite && std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && std::isfinite(s.vx[i]) &&
                 std::isfinite(s.vy[i]) && std::isfinite(s.spin[i]);
    EXPECT_TRUE(finite);
}

}  // namespace
}  // namespace furrow
