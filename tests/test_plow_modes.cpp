// furrow tests — the plow modes (plow.mode): the oscillating plow follows its imposed height exactly; the
// free blade falls at g, oscillates on its spring at the analytic frequency, rests on a bed where the
// lift carries its weight, and its energies close the ledger.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "test_support.h"

namespace furrow {
namespace {

/// One grain far from the blade (a scene needs one), no floor: the blade moves through empty space.
SceneParams emptyFreeBladeScene(double mass, double stiffness, double damping) {
    SceneParams scene;
    scene.name = "free blade in empty space";
    scene.domain.length = 40.0;
    scene.domain.floor = FloorKind::none;
    scene.grains.explicitGrains = {ExplicitGrain{30.0, 0.5, 0.5, 0, 0, 0}};
    scene.plow.mode = PlowMode::free;
    scene.plow.speed = 0.0;
    scene.plow.bladeLength = 4.0;
    scene.plow.startX = 2.0;
    scene.plow.tipDepth = 0.0;
    scene.plow.startClearance = 1.0;
    scene.plow.loweringSpeed = 4.0;
    scene.plow.bladeMass = mass;
    scene.plow.springStiffness = stiffness;
    scene.plow.springDamping = damping;
    return scene;
}

/// Steps until the blade is at depth (released), returning the release time.
double stepToRelease(World& world) {
    for (int i = 0; i < 1000000 && world.state().plow.phase != PlowPhase::holding; ++i) world.step(1);
    EXPECT_EQ(world.state().plow.phase, PlowPhase::holding);
    return world.state().plow.holdStartTime;
}

// Velocity Verlet is exact for a constant force: y = y0 - g t² / 2, v = -g t to rounding.
TEST(PlowModes, FreeBladeFallsAtG) {
    World world(emptyFreeBladeScene(3.0, 0.0, 0.0));
    world.prepareBed();
    world.placePlow();
    const double release = stepToRelease(world);
    const double y0 = world.state().plow.targetTipY;
    world.step(20000);
    const State& s = world.state();
    const double t = s.time - release;
    ASSERT_GT(t, 4.0);
    EXPECT_NEAR(s.plow.tipY, y0 - 0.5 * t * t, 1e-9 * t * t);
    EXPECT_NEAR(s.plow.velocityY, -t, 1e-9 * t);
    EXPECT_EQ(world.observables().liftForce, 0.0);
    // Every disk moves with the blade.
    const int first = s.firstPlowDisk();
    EXPECT_NEAR(s.y[first], s.plow.tipY, 1e-12);
    EXPECT_EQ(s.vy[first + s.plowDiskCount - 1], s.plow.velocityY);
    // The ledger: E_blade = ½ M v² + M g (y - y0) stays zero.
    EXPECT_NEAR(world.observables().bladeKinetic + world.observables().bladePotential, 0.0, 1e-8 * 3.0 * t * t);
}

// Released at rest at the spring's reference height, under gravity: y - y_ref = -(M g / k)(1 - cos w t)
// with w = sqrt(k / M); with a damper, the underdamped response of w_d = w sqrt(1 - zeta²). Verlet's
// phase error is (w dt)² / 24 per radian: 1e-9 here, so 1e-6 of the amplitude over two periods. The
// damper, like the contacts' damping, acts with the half-step velocity v(n+1/2): a first-order lag of
// dt/2 in its force, c dt / (2 M) ~ 3e-5 of the motion per unit time here, so 2e-4 of the amplitude.
TEST(PlowModes, SpringBladeOscillatesAtItsNaturalFrequency) {
    const double mass = 4.0, stiffness = 9.0;
    for (const double damping : {0.0, 1.2}) {
        World world(emptyFreeBladeScene(mass, stiffness, damping));
        world.prepareBed();
        world.placePlow();
        const double release = stepToRelease(world);
        const double reference = world.state().plow.targetTipY;
        const double omega = std::sqrt(stiffness / mass), zeta = damping / (2 * std::sqrt(stiffness * mass));
        const double omegaD = omega * std::sqrt(1 - zeta * zeta), amplitude = mass / stiffness;
        const double dt = world.model().timeStep;
        const auto steps = static_cast<std::int64_t>(2 * 2 * std::numbers::pi / omega / dt);
        double worst = 0;
        for (std::int64_t i = 0; i < steps; i += 50) {
            world.step(50);
            const double t = world.state().time - release;
            const double expected = -amplitude * (1 - std::exp(-zeta * omega * t) *
                                                          (std::cos(omegaD * t) + zeta * omega / omegaD * std::sin(omegaD * t)));
            worst = std::max(worst, std::fabs(world.state().plow.tipY - reference - expected));
        }
        EXPECT_LT(worst, (damping > 0 ? 2e-4 : 1e-6) * amplitude) << "damping " << damping;
        if (damping > 0) {
            EXPECT_GT(world.observables().bladeDampingDissipation, 0.0);
        }
        EXPECT_LT(std::fabs(world.observables().energyResidual), 1e-6 * mass * amplitude) << "damping " << damping;
    }
}

// The free blade's spring and damper add their own time-step limit (furrow/stability.h): velocity Verlet on
// M y'' = -k y - c y' is stable only for dt below linearStableTimeStep(k, c, M) (2 (sqrt(1 + zeta^2) - zeta)
// / omega_0; a pure damper 2 M / c). A stiff arm on a light blade sets the scene's limit; the blade in empty
// space stays bounded at 0.9 of it and runs away at 1.1 of it. The limit follows a live change of the arm.
TEST(PlowModes, FreeBladeArmSetsItsTimeStepLimit) {
    const double mass = 0.5, stiffness = 4e6, damping = 200.0;
    const double limit = linearStableTimeStep(Integrator::velocityVerlet, stiffness, damping, mass);
    const double omega = std::sqrt(stiffness / mass), zeta = damping / (2 * std::sqrt(stiffness * mass));
    EXPECT_NEAR(limit, 2 * (std::sqrt(1 + zeta * zeta) - zeta) / omega, 1e-9 * limit);
    SceneParams scene = emptyFreeBladeScene(mass, stiffness, damping);
    const Model model = World(scene).model();
    ASSERT_LT(limit, 0.5 * World(emptyFreeBladeScene(mass, 0.0, 0.0)).model().stability.stableTimeStep);  // below the contacts' limit
    EXPECT_DOUBLE_EQ(model.stability.stableTimeStep, limit);
    EXPECT_EQ(model.stability.stiffestPair, "free blade's spring and damper");
    for (const double fraction : {0.9, 1.1}) {
        scene.numerics.timeStepOverTau = fraction * limit / model.tau;
        World world(scene);
        world.prepareBed();
        world.placePlow();
        stepToRelease(world);
        const double offset = mass / stiffness;  // the static sag under its weight: the swing's amplitude
        double worst = 0;
        // Stop once it has run away (a blade a few d off would be far outside the neighbour grid).
        for (int i = 0; i < 400 && worst < 1e6 * offset; ++i) {
            world.step(1);
            worst = std::max(worst, std::fabs(world.state().plow.tipY - world.state().plow.targetTipY));
        }
        if (fraction < 1) {
            EXPECT_LT(worst, 2.5 * offset) << "dt = " << fraction << " of the limit";
        } else {
            EXPECT_GT(worst, 1e6 * offset) << "dt = " << fraction << " of the limit";
        }
    }
    // A pure damper: 2 M / c; no arm: the blade adds no limit of its own.
    World damped(emptyFreeBladeScene(mass, 0.0, 1e4));
    EXPECT_NEAR(damped.model().stability.stableTimeStep, 2 * mass / 1e4, 1e-9 * 2 * mass / 1e4);
    EXPECT_EQ(damped.model().stability.stiffestPair, "free blade's damper");
    damped.setPlowMotion(0, 0, mass, 0.0, 0.0);
    EXPECT_EQ(damped.model().stability.stiffestPair.find("free blade's"), std::string::npos) << damped.model().stability.stiffestPair;
}

// The imposed oscillation: after reaching its depth the tip is at y_hold + A sin(2 pi f (t - t_hold)) at
// every step, bit for bit, whatever the grains push, and the disks move with it.
TEST(PlowModes, OscillatingPlowFollowsItsHeightExactly) {
    SceneParams scene = testing::smallPlowScene(300, 20.0, 5.0, 1.0);
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    scene.plow.mode = PlowMode::oscillating;
    scene.plow.amplitude = 0.4;
    scene.plow.frequency = 0.5;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    const double release = stepToRelease(world);
    const double hold = world.state().plow.targetTipY;
    const double omega = 2 * std::numbers::pi * scene.plow.frequency;
    double lowest = hold, highest = hold;
    for (int i = 0; i < 12000; ++i) {
        world.step(1);
        const State& s = world.state();
        const double phase = omega * (s.time - release);
        ASSERT_EQ(s.plow.tipY, hold + scene.plow.amplitude * std::sin(phase)) << "step " << s.step;
        ASSERT_EQ(s.plow.velocityY, scene.plow.amplitude * omega * std::cos(phase)) << "step " << s.step;
        ASSERT_EQ(s.y[s.firstPlowDisk()], s.plow.tipY);
        lowest = std::min(lowest, s.plow.tipY);
        highest = std::max(highest, s.plow.tipY);
    }
    // 12000 steps are more than a period: the whole swing was covered, with the grains pushing.
    EXPECT_NEAR(highest - lowest, 2 * scene.plow.amplitude, 1e-3);
    EXPECT_GT(world.observables().injectedWork, 0.0);
}

// A free blade set on a static bed (v = 0), with a damper to settle it, sinks until the grains' lift
// carries its weight: at rest, <F_L> = M g within 2 % (the grains' own creep and the contacts' rattle
// over the window are below that), with the tip below the surface it was released at.
TEST(PlowModes, FreeBladeRestsWhereLiftBalancesWeight) {
    SceneParams scene = testing::smallPlowScene(300, 20.0, 5.0, 0.0);
    scene.plow.speed = 0.0;
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    scene.plow.mode = PlowMode::free;
    scene.plow.bladeMass = 8.0;
    scene.plow.springDamping = 40.0;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    const double release = stepToRelease(world);
    (void)release;
    const double releasedAt = world.state().plow.tipY;
    const double dt = world.model().timeStep;
    world.step(static_cast<std::int64_t>(15.0 / dt));
    double lift = 0, speed = 0;
    const int samples = 200;
    for (int i = 0; i < samples; ++i) {
        world.step(100);
        lift += world.observables().liftForce / samples;
        speed = std::max(speed, std::fabs(world.state().plow.velocityY));
    }
    const double weight = scene.plow.bladeMass * scene.domain.gravity;
    EXPECT_NEAR(lift, weight, 0.02 * weight);
    EXPECT_LT(speed, 0.01);
    EXPECT_LT(world.state().plow.tipY, releasedAt);
    EXPECT_GT(world.state().plow.tipY, 0.0) << "the blade went through the bed";
}

// Plowing with a free blade on a spring and damper: the blade's kinetic and potential energy, the damper's
// dissipation and the horizontal work close the ledger to the tolerance of the fixed plow (0.5 % of W_i).
TEST(PlowModes, LedgerClosesWithAFreeBlade) {
    SceneParams scene = testing::smallPlowScene(400, 25.0, 6.0, 1.5);
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    scene.plow.mode = PlowMode::free;
    scene.plow.bladeMass = 30.0;
    scene.plow.springStiffness = 20.0;
    scene.plow.springDamping = 5.0;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    world.step(12000);
    const Observables& o = world.observables();
    ASSERT_EQ(world.state().plow.phase, PlowPhase::holding);
    EXPECT_GT(o.injectedWork, 400.0);
    EXPECT_GT(o.bladeDampingDissipation, 0.0);
    EXPECT_NE(o.bladeVelocityY, 0.0) << "the blade never moved";
    EXPECT_LT(std::fabs(o.energyResidual), 0.005 * o.injectedWork)
        << "residual " << o.energyResidual << " of injected work " << o.injectedWork;
}

// The modes' keys are checked only in their mode.
TEST(PlowModes, ValidationNamesTheModesParameters) {
    SceneParams scene = testing::smallPlowScene(100, 20.0, 5.0, 1.0);
    scene.plow.bladeMass = -1;
    EXPECT_NO_THROW(validateScene(scene));  // a fixed plow has no mass
    scene.plow.mode = PlowMode::free;
    try {
        validateScene(scene);
        FAIL() << "a negative blade mass was accepted";
    } catch (const ParameterError& error) {
        EXPECT_NE(std::string(error.what()).find("plow.bladeMass"), std::string::npos) << error.what();
    }
    scene.plow.bladeMass = 5;
    scene.numerics.integrator = Integrator::gear;
    EXPECT_THROW(validateScene(scene), ParameterError);
    scene.numerics.integrator = Integrator::velocityVerlet;
    scene.plow.mode = PlowMode::oscillating;
    scene.plow.frequency = -0.1;
    EXPECT_THROW(validateScene(scene), ParameterError);
}

}  // namespace
}  // namespace furrow
