// furrow tests — [numerics] precision = "float": the pair kernel in single precision against the double
// one on the collision problems (within the float tolerance stated below), where float bites (a resting
// contact's tiny overlap; positions near x = 500 d), the combinations it runs with (spring model, Gear,
// adaptive activity, the blade, the flat wall; Gear's ledger in float: GearLedger in
// tests/test_integrators.cpp) and the scenes it refuses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "furrow/contact_law.h"
#include "scene_keys.h"
#include "furrow/stability.h"
#include "furrow/world.h"
#include "test_support.h"

namespace furrow {
namespace {

using testing::measureCollision;
using testing::twoDiskScene;

constexpr double kUnitRoundoff = FloatResolution::unitRoundoff;  // 2^-24

/// An oblique collision of grains r1 and r2 (offset in y, friction on: the tangential law and the spin
/// take part) centred at x0 of the paper's 500 d period; x0 = 500 puts the pair across the periodic edge.
SceneParams collisionScene(double r1, double r2, Precision precision, TangentialModel model, double x0) {
    SceneParams scene = twoDiskScene(500);
    scene.numerics.precision = precision;
    scene.material.tangentialModel = model;
    scene.material.friction = 0.3;
    auto wrap = [](double x) { return x - 500 * std::floor(x / 500); };
    scene.grains.explicitGrains = {ExplicitGrain{wrap(x0 - r1 - 0.05), 5.0, r1, 1.0, 0.0, 0.0},
                                   ExplicitGrain{wrap(x0 + r2 + 0.05), 5.0 + 0.3 * (r1 + r2), r2, -1.0, 0.0, 0.0}};
    return scene;
}

// The float tolerance of a collision. The law's inputs are rounded to float (relative u = 6e-8) and the
// overlap is known to u (r_i + r_j) = 5e-8 d; the normal force is then off by at most
// k_n u (r_i + r_j) ~ 4e-4 m̄ g per step (k_n = 8000 for the smallest pair), about 4e-6 of the peak force
// k_n delta_max (delta_max ~ 0.014 d at an approach speed of 2). Even if those errors all had one sign
// over the ~100 steps of contact, the impulse (and so the restitution and the final velocities) would be
// off by ~1.5e-5 of itself, and the release time by as much. Tolerance: 3e-5 (restitution and contact
// time relative to the double kernel's, final velocities relative to the approach speed); measured here:
// at most 3.1e-6.
constexpr double kCollisionTolerance = 3e-5;

TEST(FloatPrecision, CollisionsAgreeWithDoubleWithinFloatTolerance) {
    for (Integrator integrator : {Integrator::velocityVerlet, Integrator::symplecticEuler, Integrator::gear})
        for (TangentialModel model : {TangentialModel::regularizedCoulomb, TangentialModel::spring})
            for (double x0 : {10.0, 499.0, 500.0})
                for (const auto& [r1, r2] : {std::pair{0.4, 0.4}, std::pair{0.5, 0.5}, std::pair{0.6, 0.6}, std::pair{0.4, 0.6}}) {
                    if (integrator == Integrator::gear && model == TangentialModel::spring) continue;  // refused
                    SceneParams singleScene = collisionScene(r1, r2, Precision::singlePrecision, model, x0);
                    SceneParams doubleScene = collisionScene(r1, r2, Precision::doublePrecision, model, x0);
                    singleScene.numerics.integrator = doubleScene.numerics.integrator = integrator;
                    World single(singleScene), reference(doubleScene);
                    single.prepareBed();
                    reference.prepareBed();
                    const auto f = measureCollision(single), d = measureCollision(reference);
                    const std::string where = "r " + std::to_string(r1) + " " + std::to_string(r2) + " x0 " +
                                              std::to_string(x0) + " " + integratorName(integrator) +
                                              (model == TangentialModel::spring ? " spring" : "");
                    ASSERT_EQ(f.contacts, 1) << where;
                    EXPECT_NEAR(f.restitution / d.restitution, 1.0, kCollisionTolerance) << where;
                    EXPECT_NEAR(f.duration / d.duration, 1.0, kCollisionTolerance) << where;
                    for (auto [a, b] : {std::pair{f.finalVx0, d.finalVx0}, std::pair{f.finalVy0, d.finalVy0},
                                        std::pair{f.finalVx1, d.finalVx1}, std::pair{f.finalVy1, d.finalVy1}})
                        EXPECT_NEAR(a, b, kCollisionTolerance * d.approachSpeed) << where;
                    // And it is not the double kernel under another name: the bits differ.
                    EXPECT_NE(f.finalVy0, d.finalVy0) << where;
                }
}

// The same collision against the analytic clipped spring-dashpot (the accuracy chart's problem): the
// float kernel's error is the double kernel's (the time step's) plus at most the float tolerance.
TEST(FloatPrecision, CollisionAgainstAnalyticAsDoublePlusTolerance) {
    for (const auto& [r1, r2] : {std::pair{0.4, 0.4}, std::pair{0.6, 0.6}, std::pair{0.4, 0.6}}) {
        auto errors = [&, r1 = r1, r2 = r2](Precision precision) {
            SceneParams scene = collisionScene(r1, r2, precision, TangentialModel::regularizedCoulomb, 250);
            scene.material.friction = 0;
            scene.grains.explicitGrains[1].y = 5.0;  // head on
            World world(scene);
            world.prepareBed();
            const auto exact = testing::analyticPair(world, r1, r2);
            const auto m = measureCollision(world);
            return std::pair{m.restitution / exact.restitution - 1, m.duration / exact.contactDuration - 1};
        };
        const auto [restitutionSingle, durationSingle] = errors(Precision::singlePrecision);
        const auto [restitutionDouble, durationDouble] = errors(Precision::doublePrecision);
        EXPECT_LT(std::fabs(restitutionSingle), std::fabs(restitutionDouble) + kCollisionTolerance) << r1 << " " << r2;
        EXPECT_LT(std::fabs(durationSingle), std::fabs(durationDouble) + kCollisionTolerance) << r1 << " " << r2;
    }
}

/// A grain resting on another on the flat wall at x (frictionless, so only the normal law holds it),
/// after 20 time units: the grain-grain overlap over its exact value m g / k_n, minus 1, and how fast the
/// grains still move.
struct Resting {
    double overlapError = 0;  ///< (dimensionless)
    double speed = 0;         ///< the larger |v_y| (unit: sqrt(g d))
};

Resting restingPair(Precision precision, double x, double length) {
    SceneParams scene;
    scene.name = "two grains stacked on the wall";
    scene.domain.length = length;
    scene.domain.floor = FloorKind::flatWall;
    scene.plow.enabled = false;
    scene.material.friction = 0;
    scene.numerics.precision = precision;
    scene.grains.explicitGrains = {ExplicitGrain{x, 0.5, 0.5, 0, 0, 0}, ExplicitGrain{x, 1.5, 0.5, 0, 0, 0}};
    World world(scene);
    world.prepareBed();
    world.step(static_cast<std::int64_t>(20.0 / world.model().timeStep));  // damped to rest in double
    const State& s = world.state();
    const double overlap = 1.0 - std::fabs(s.y[1] - s.y[0]);
    const double expected = 1.0 / normalStiffness(scene.material.stiffness, 0.25);  // m = m̄ = 1, g = 1
    return {overlap / expected - 1, std::max(std::fabs(s.vy[0]), std::fabs(s.vy[1]))};
}

// Where float bites: a resting contact. Its whole overlap m g / k_n is 1e-4 d here (k_n = 1e4), the
// difference of two numbers near r_i + r_j = 1 that the float kernel knows only to u (r_i + r_j) = 6e-8:
// the resting overlap (and force) is off by up to about 1e-3 of itself in float, 1e-12 in double. Near
// x = 500 d it is the same: the centres' difference is formed in double before it is rounded to float.
// And a float pair never comes exactly to rest: its force is a staircase in the overlap (steps of
// k_n u (r_i + r_j) = 6e-4 m g), which no position balances exactly, so the grains chatter at ~1e-7
// sqrt(g d) where the double ones stop (1e-13); far below any sleep speed (numerics.sleep_speed).
TEST(FloatPrecision, RestingOverlapShowsFloatRounding) {
    const double expected = 1.0 / normalStiffness(1e4, 0.25);
    const double bound = 4 * kUnitRoundoff * 1.0 / expected;  // a few roundings of r_i + r_j, over delta
    for (double x : {5.0, 499.5}) {
        const Resting d = restingPair(Precision::doublePrecision, x, 500);
        const Resting f = restingPair(Precision::singlePrecision, x, 500);
        EXPECT_LT(std::fabs(d.overlapError), 1e-9) << "x " << x;
        EXPECT_LT(std::fabs(f.overlapError), bound) << "x " << x;
        EXPECT_GT(std::fabs(f.overlapError), 100 * std::fabs(d.overlapError))
            << "x " << x << ": float " << f.overlapError << ", double " << d.overlapError;
        EXPECT_LT(d.speed, 1e-10) << "x " << x;
        EXPECT_LT(f.speed, 1e-5) << "x " << x;
    }
}

// Why the differences are formed in double: float positions near x = 500 d are only good to
// ulp(500)/2 = 1.5e-5 d, 15 % of the 1e-4 d resting overlap above, and the overlap of two such grains
// side by side would be wrong by that much. Shown on the law's own inputs: the kernel's (double
// difference, then float) against float positions subtracted.
TEST(FloatPrecision, FloatPositionsNear500dWouldLoseTheOverlap) {
    const double overlap = 1e-4, xi = 499.5, xj = xi - (1.0 - overlap);
    const double kernel = 1.0 - static_cast<double>(static_cast<float>(xi - xj));
    const double naive = 1.0 - static_cast<double>(static_cast<float>(xi) - static_cast<float>(xj));
    EXPECT_LT(std::fabs(kernel / overlap - 1), 2 * kUnitRoundoff / overlap);
    EXPECT_GT(std::fabs(naive / overlap - 1), 0.01) << "float positions: overlap " << naive << " for " << overlap;
}

// The blade, the floor of frozen grains and the spring model in float: a short plowing run closes the
// energy ledger as tightly as EnergyLedger.PlowingRunCloses asks of double (0.5 % of the injected work).
// (The two kernels' runs part after a few hundred steps, as any two roundings of a granular flow do; how
// far their mean forces differ, against the window's noise, is `furrow accuracy`'s plow problem.)
TEST(FloatPrecision, PlowRunClosesTheLedger) {
    for (TangentialModel model : {TangentialModel::regularizedCoulomb, TangentialModel::spring}) {
        SceneParams scene = testing::smallPlowScene(400, 25.0, 6.0, 1.5);
        scene.plow.loweringSpeed = 2.0;
        scene.plow.startClearance = 0.2;
        scene.material.tangentialModel = model;
        scene.numerics.precision = Precision::singlePrecision;
        World world(scene);
        world.prepareBed();
        world.placePlow();
        world.step(8000);
        const Observables& o = world.observables();
        EXPECT_EQ(world.state().plow.phase, PlowPhase::holding);
        EXPECT_GT(o.injectedWork, 400.0);
        EXPECT_LT(std::fabs(o.energyResidual), 0.005 * o.injectedWork)
            << (model == TangentialModel::spring ? "spring" : "regularized") << " residual " << o.energyResidual
            << " of " << o.injectedWork;
    }
}

// Adaptive activity in float: a settled bed falls asleep (the float forces are still a function of the
// positions, so a still grain feels the same force each step), the thread count does not change the bits,
// and the ledger stays closed.
TEST(FloatPrecision, AdaptiveBedFallsAsleepWithTheSameBitsOnTwoThreads) {
    SceneParams scene = testing::smallPlowScene(600, 30.0, 6.0, 1.5);
    scene.plow.enabled = false;
    scene.preparation.settledKineticEnergy = 1e-5;
    scene.numerics.precision = Precision::singlePrecision;
    World prepared(scene);
    prepared.prepareBed();
    const State bed = prepared.captureState();
    scene.numerics.activity = ActivityMode::adaptive;
    scene.numerics.sleepTime = 0.25;
    std::uint64_t hashes[2] = {0, 0};
    for (int threads : {1, 2}) {
        scene.numerics.threads = threads;
        World world(scene);
        world.restoreState(bed);
        world.resetLedger();
        world.step(8000);
        EXPECT_LT(world.observables().awakeFraction, 0.05) << threads << " threads";
        EXPECT_LT(std::fabs(world.observables().energyResidual), 1e-3) << threads << " threads";
        hashes[threads - 1] = stateHash(world.state());
    }
    EXPECT_EQ(hashes[0], hashes[1]);
}

// The flat wall's law runs in double in either precision: a disk sliding on the wall (no pair) has the
// same bits with precision = "float" as with "double".
TEST(FloatPrecision, WallContactIsDoubleInEitherPrecision) {
    std::uint64_t hashes[2];
    for (Precision precision : {Precision::doublePrecision, Precision::singlePrecision}) {
        SceneParams scene;
        scene.domain.length = 40;
        scene.domain.floor = FloorKind::flatWall;
        scene.plow.enabled = false;
        scene.numerics.precision = precision;
        scene.grains.explicitGrains = {ExplicitGrain{2, 0.5, 0.5, 3.0, 0, 0}};
        World world(scene);
        world.prepareBed();
        world.step(5000);
        hashes[precision == Precision::singlePrecision] = stateHash(world.state());
    }
    EXPECT_EQ(hashes[0], hashes[1]);
}

// Refused where float cannot resolve the resting forces: at k = 1e6 the smallest pair's force step
// k_n u (r_i + r_j) is 6 % of the lightest grain's weight. The message names the key, the pair, and
// the stiffness float allows; the default scene (0.06 %) and a gravity-free gas at the same k pass.
TEST(FloatPrecision, RefusedWhereItCannotResolveRestingForces) {
    SceneParams scene;
    scene.numerics.precision = Precision::singlePrecision;
    EXPECT_NO_THROW(World{scene});
    const FloatResolution defaults = floatResolution(scene, grainDensity(scene.grains), 0.4);
    EXPECT_GT(defaults.weightFraction, 1e-4);
    EXPECT_LT(defaults.weightFraction, 1e-3);
    scene.material.stiffness = 1e6;
    try {
        World world(scene);
        ADD_FAILURE() << "k = 1e6 in float was accepted";
    } catch (const ParameterError& e) {
        const std::string text = e.what();
        EXPECT_EQ(sceneKeyOf(e.field()), "numerics.precision") << text;
        EXPECT_NE(text.find("grain-grain"), std::string::npos) << text;
        EXPECT_NE(text.find("material.stiffness at most"), std::string::npos) << text;
    }
    scene.numerics.precision = Precision::doublePrecision;
    EXPECT_NO_THROW(World{scene});
    SceneParams gas = twoDiskScene();
    gas.material.stiffness = 1e6;
    gas.numerics.precision = Precision::singlePrecision;
    gas.grains.explicitGrains = {ExplicitGrain{5, 5, 0.5, 1, 0, 0}, ExplicitGrain{7, 5, 0.5, -1, 0, 0}};
    EXPECT_NO_THROW(World{gas});
}

}  // namespace
}  // namespace furrow
